"""Benchmark: does the live page keep up, and what does it cost the graph? (issue 22)

``bench_graph.py``'s graph (N cameras of 20 static boxes each at 10 Hz: ~20 N tracks) is
measured without the page, then with ``i24-web`` running and the page open in headless
Chromium for the whole run.  It reports the graph's latency p50 / p99 (frame stamp to
track publication) both ways and their ratio, the page's updates per second (frames it
received over the run), the tracks it drew at the end, and the CPU of ``i24-web`` and of
Chromium (% of one core).  Figures are medians over ``--runs`` (alternating, without then
with).  Target: >= 5 page updates a second with 24 cameras and ~500 tracks, the graph's p99
within 10 % of its p99 without the page.

    .venv/bin/python bench/bench_web.py --cameras 24 --seconds 20 --runs 3
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import bench_graph
from bench_graph import cpu_seconds, descendants

BIN = Path(sys.executable).parent
CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


class OpenPage:
    """``i24-web`` and the page open in headless Chromium, from ``start()`` to ``stop()``."""

    def __init__(self) -> None:
        self.stats: dict[str, Any] = {}

    def start(self) -> None:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        self.web = subprocess.Popen([str(BIN / "i24-web"), "--ros-args", "-p",
                                     f"port:={self.port}"], stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{self.port}/", timeout=1).read()
                break
            except OSError:
                time.sleep(0.2)
        options = webdriver.ChromeOptions()
        options.binary_location = CHROMIUM
        self.profile = tempfile.TemporaryDirectory(prefix="i24-bench-web-")
        for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update",
                     "--disable-sync", "--window-size=1300,1100",
                     f"--user-data-dir={self.profile.name}"):
            options.add_argument(flag)
        self.service = Service(DRIVER)
        self.driver = webdriver.Chrome(service=self.service, options=options)
        self.driver.get(f"http://127.0.0.1:{self.port}/")
        self.pids = [self.web.pid, *descendants(self.service.process.pid)]
        self.cpu0, self.t0 = cpu_seconds(self.pids), time.monotonic()
        self.frames0 = int(self.driver.execute_script("return document.body.dataset.frames"))

    def stop(self) -> None:
        frames = int(self.driver.execute_script("return document.body.dataset.frames"))
        drawn = int(self.driver.execute_script("return document.body.dataset.drawn || 0"))
        wall = time.monotonic() - self.t0
        cpu = cpu_seconds(self.pids)
        web = 100 * (cpu.get(self.web.pid, 0) - self.cpu0.get(self.web.pid, 0)) / wall
        chromium = 100 * sum(cpu[p] - self.cpu0.get(p, 0) for p in cpu
                             if p != self.web.pid) / wall
        self.stats = {"page_hz": (frames - self.frames0) / wall, "drawn": drawn,
                      "web_cpu": web, "chromium_cpu": chromium}
        self.driver.quit()
        self.profile.cleanup()
        self.web.terminate()
        self.web.wait(timeout=30)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cameras", type=int, default=24)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    if not (os.path.exists(CHROMIUM) and os.path.exists(DRIVER)):
        raise SystemExit("bench_web: needs Debian's chromium and chromium-driver")
    from i24_msgs_py.env import configure_ros_environment

    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "79")
    without, with_page, pages = [], [], []
    for k in range(args.runs):
        r = bench_graph.run("processes", args.cameras, args.seconds, 3.0, "events", 0.5)
        without.append(r)
        page = OpenPage()
        w = bench_graph.run("processes", args.cameras, args.seconds, 3.0, "events", 0.5,
                            beside=page)
        with_page.append(w)
        pages.append(page.stats)
        print(f"run {k + 1}: without the page p50 {r.p50_ms:.1f} p99 {r.p99_ms:.1f} ms "
              f"(lost {r.lost}, late {r.late}); with it p50 {w.p50_ms:.1f} p99 "
              f"{w.p99_ms:.1f} ms (lost {w.lost}, late {w.late}); page "
              f"{page.stats['page_hz']:.1f} updates/s, {page.stats['drawn']} tracks drawn, "
              f"i24-web {page.stats['web_cpu']:.0f} %, chromium "
              f"{page.stats['chromium_cpu']:.0f} % of a core", flush=True)
    p99 = statistics.median(r.p99_ms for r in without)
    p99_page = statistics.median(r.p99_ms for r in with_page)
    print(f"\nmedians over {args.runs} runs, {args.cameras} cameras:")
    print(f"  graph p99 without the page {p99:.1f} ms, with it {p99_page:.1f} ms "
          f"(ratio {p99_page / p99:.2f}; target <= 1.10)")
    print(f"  page {statistics.median(p['page_hz'] for p in pages):.1f} updates/s "
          f"(target >= 5), {statistics.median(p['drawn'] for p in pages):.0f} tracks drawn, "
          f"i24-web {statistics.median(p['web_cpu'] for p in pages):.0f} %, chromium "
          f"{statistics.median(p['chromium_cpu'] for p in pages):.0f} % of a core")
    return 0


if __name__ == "__main__":
    sys.exit(main())

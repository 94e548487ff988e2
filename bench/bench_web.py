"""Benchmark: does the live page keep up, and what does it cost the graph? (issue 22)

``bench_graph.py``'s graph (N cameras of 20 static boxes each at 10 Hz: ~20 N tracks) runs
for ``--seconds`` while the page is closed for ``--period`` s, then open (``i24-web``
running and the page loaded in headless Chromium at niceness ``--chromium-nice``, or with
``--viewer remote`` a client that only receives the updates, as of a browser on another
machine) for as long, in turn.  One graph run
holds both, because the graph's own latency moves more between runs (its timers' phase
against the frames': p50 25-47 ms over five runs) than the page moves it.  It reports the
graph's latency p50 / p99 (frame stamp to track publication) with the page closed and
open, ``--settle`` s after each opening and closing left out, and their ratio per run; the
page's updates per second, the tracks it drew, and the CPU of ``i24-web`` and of the viewer
(% of one core).  Target: >= 5 page updates a second with 24 cameras and ~500 tracks, the
graph's p99 within 10 % of its p99 without the page.

    .venv/bin/python bench/bench_web.py --cameras 24 --seconds 100 --runs 3
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import bench_graph
import numpy as np
from bench_graph import cpu_seconds, descendants

BIN = Path(sys.executable).parent
CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"


class ChromiumViewer:
    """The page open in headless Chromium (its driver and browser at niceness ``nice``)."""

    def __init__(self, port: int, nice: int) -> None:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service

        options = webdriver.ChromeOptions()
        options.binary_location = CHROMIUM
        self.profile = tempfile.TemporaryDirectory(prefix="i24-bench-web-")
        for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update",
                     "--disable-sync", "--window-size=1300,1100",
                     f"--user-data-dir={self.profile.name}"):
            options.add_argument(flag)
        self.service = Service(DRIVER, popen_kw={"preexec_fn": lambda: os.nice(nice)})
        self.driver = webdriver.Chrome(service=self.service, options=options)
        self.driver.get(f"http://127.0.0.1:{port}/")
        self.pids = descendants(self.service.process.pid)

    def frames(self) -> int:
        """Updates the page has received so far."""
        return int(self.driver.execute_script("return document.body.dataset.frames"))

    def counts(self) -> tuple[int, int]:
        """(updates received, tracks drawn) so far."""
        return self.frames(), int(self.driver.execute_script(
            "return document.body.dataset.drawn || 0"))

    def close(self) -> None:
        self.driver.quit()
        self.profile.cleanup()


class RemoteViewer:
    """A WebSocket client that only receives the updates (``--viewer-client``): what the
    graph's machine sees of a browser on another machine."""

    def __init__(self, port: int) -> None:
        self.client = subprocess.Popen(
            [sys.executable, __file__, "--viewer-client", str(port)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.pids = [self.client.pid]

    def frames(self) -> int:
        return 0                                 # counted from its start, told by counts()

    def counts(self) -> tuple[int, int]:
        """(updates received, 0): the client is told to stop, prints its count, exits."""
        self.client.stdin.close()
        frames = int(self.client.stdout.read().strip() or 0)
        self.client.wait(timeout=30)
        return frames, 0

    def close(self) -> None:
        pass


class OpenPage:
    """``i24-web`` and a viewer (:class:`ChromiumViewer` at niceness ``nice``, or
    :class:`RemoteViewer`) from ``start()`` to ``stop()``."""

    def __init__(self, viewer: str = "chromium", nice: int = 0) -> None:
        self.viewer, self.nice = viewer, nice
        self.stats: dict[str, Any] = {}

    def start(self) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.web = subprocess.Popen([str(BIN / "i24-web"), "--ros-args", "-p",
                                     f"port:={port}"], stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=1).read()
                break
            except OSError:
                time.sleep(0.2)
        self.page = RemoteViewer(port) if self.viewer == "remote" \
            else ChromiumViewer(port, self.nice)
        self.pids = [self.web.pid, *self.page.pids]
        self.cpu0, self.t0 = cpu_seconds(self.pids), time.monotonic()
        self.frames0 = self.page.frames()

    def stop(self) -> None:
        frames, drawn = self.page.counts()
        wall = time.monotonic() - self.t0
        cpu = cpu_seconds(self.pids)             # before the browser's processes end
        self.page.close()
        web = 100 * (cpu.get(self.web.pid, 0) - self.cpu0.get(self.web.pid, 0)) / wall
        viewer = 100 * sum(cpu[p] - self.cpu0.get(p, 0) for p in cpu
                           if p != self.web.pid) / wall
        self.stats = {"page_hz": (frames - self.frames0) / wall, "drawn": drawn,
                      "web_cpu": web, "viewer_cpu": viewer}
        self.web.terminate()
        self.web.wait(timeout=30)


def viewer_client(port: int) -> int:
    """``--viewer-client PORT``: receive the page's updates until stdin closes, then print
    how many frames came (a browser elsewhere: only its socket is on this machine)."""
    from websockets.sync.client import connect

    done = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    frames = 0
    with connect(f"ws://127.0.0.1:{port}/ws", max_size=None) as ws:
        while not done.is_set():
            try:
                message = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            frames += isinstance(message, str) and '"type": "frame"' in message[:40]
    print(frames, flush=True)
    return 0


class Alternating:
    """The page closed for ``period_s``, then open for ``period_s``, and so on, from
    ``start()`` to ``stop()``, in a thread beside one graph run: the windows (monotonic s)
    exclude ``settle_s`` after each opening and closing (Chromium starting and exiting)."""

    def __init__(self, period_s: float, settle_s: float, viewer: str, nice: int) -> None:
        self.period_s, self.settle_s = period_s, settle_s
        self.viewer, self.nice = viewer, nice
        self.windows: list[tuple[float, float, bool]] = []
        self.pages: list[dict[str, Any]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def _window(self, is_open: bool) -> None:
        t0 = time.monotonic()
        self._stop.wait(self.period_s)
        self.windows.append((t0, time.monotonic(), is_open))

    def _loop(self) -> None:
        while not self._stop.is_set():
            self._window(False)
            if self._stop.is_set():
                return
            page = OpenPage(self.viewer, self.nice)
            page.start()
            self._stop.wait(self.settle_s)
            if not self._stop.is_set():
                self._window(True)
            page.stop()
            self.pages.append(page.stats)
            self._stop.wait(self.settle_s)

    def split(self, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The latencies (ms) of ``samples`` (K, 2: receive time, latency) received with
        the page closed and with it open."""
        out: tuple[list[np.ndarray], list[np.ndarray]] = ([], [])
        for t0, t1, is_open in self.windows:
            inside = (samples[:, 0] >= t0) & (samples[:, 0] <= t1)
            out[is_open].append(samples[inside, 1])
        return tuple(np.concatenate(x) if x else np.zeros(0) for x in out)  # type: ignore


def figure(closed: list[np.ndarray], opened: list[np.ndarray], viewer: str, path: Path
           ) -> None:
    """Per run, the p50 / p99 with the page closed and open; and all runs' latency CDFs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    runs = np.arange(1, len(closed) + 1)
    for q, style in ((50, "o--"), (99, "o-")):
        a.plot(runs, [np.percentile(c, q) for c in closed], style, color="tab:grey",
               label=f"page closed p{q}")
        a.plot(runs, [np.percentile(o, q) for o in opened], style, color="tab:blue",
               label=f"page open p{q}")
    a.set_xticks(runs)
    a.set_xlabel("run (one graph run each, the page closed and open in turn)")
    a.set_ylabel("graph latency (ms)")
    a.legend(fontsize=8)
    for data, color, label in ((closed, "tab:grey", "closed"), (opened, "tab:blue", "open")):
        x = np.sort(np.concatenate(data))
        b.plot(x, np.arange(1, len(x) + 1) / len(x), color=color, label=f"page {label}")
    b.axhline(0.99, color="tab:red", lw=0.8, ls=":")
    b.set_xlabel("graph latency, frame stamp to /i24/tracks (ms)")
    b.set_ylabel("fraction of steps")
    b.legend()
    fig.suptitle(f"bench_web.py: the live page's cost to the graph (viewer: {viewer})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"figure: {path}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cameras", type=int, default=24)
    parser.add_argument("--seconds", type=float, default=100.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--period", type=float, default=10.0,
                        help="seconds the page stays closed, then open, in turn")
    parser.add_argument("--settle", type=float, default=3.0,
                        help="seconds left out after the page opens or closes")
    parser.add_argument("--viewer", choices=("chromium", "remote"), default="chromium",
                        help="the page in headless Chromium on this machine, or a client "
                        "that only receives the updates (a browser on another machine)")
    parser.add_argument("--chromium-nice", type=int, default=0,
                        help="niceness Chromium runs at (a viewer on the graph's machine)")
    parser.add_argument("--viewer-client", type=int, metavar="PORT", help=argparse.SUPPRESS)
    parser.add_argument("--figure", type=Path,
                        default=Path(__file__).resolve().parents[1] / "docs" / "figures"
                        / "bench_web.png")
    args = parser.parse_args()
    if args.viewer_client:
        return viewer_client(args.viewer_client)
    if not (os.path.exists(CHROMIUM) and os.path.exists(DRIVER)):
        raise SystemExit("bench_web: needs Debian's chromium and chromium-driver")
    from i24_msgs_py.env import configure_ros_environment

    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "79")
    ratios, closed_all, open_all, pages = [], [], [], []
    for k in range(args.runs):
        page = Alternating(args.period, args.settle, args.viewer, args.chromium_nice)
        r = bench_graph.run("processes", args.cameras, args.seconds, 3.0, "events", 0.5,
                            beside=page)
        closed, opened = page.split(r.samples)
        p99c, p99o = np.percentile(closed, 99), np.percentile(opened, 99)
        ratios.append(p99o / p99c)
        closed_all.append(closed)
        open_all.append(opened)
        pages.extend(page.pages)
        print(f"run {k + 1}: lost {r.lost}, late {r.late}; page closed p50 "
              f"{np.percentile(closed, 50):.1f} p99 {p99c:.1f} ms ({len(closed)} steps), open "
              f"p50 {np.percentile(opened, 50):.1f} p99 {p99o:.1f} ms ({len(opened)} steps): "
              f"ratio {p99o / p99c:.2f}; page "
              f"{statistics.median(p['page_hz'] for p in page.pages):.1f} updates/s, "
              f"i24-web {statistics.median(p['web_cpu'] for p in page.pages):.0f} %, viewer "
              f"{statistics.median(p['viewer_cpu'] for p in page.pages):.0f} % of a core "
              f"({len(page.pages)} openings)", flush=True)
    closed, opened = np.concatenate(closed_all), np.concatenate(open_all)
    print(f"\n{args.runs} runs, {args.cameras} cameras, the page ({args.viewer}, nice "
          f"{args.chromium_nice}) closed and open in turn for {args.period:.0f} s:")
    print(f"  graph p99 page closed {np.percentile(closed, 99):.1f} ms, open "
          f"{np.percentile(opened, 99):.1f} ms (all runs' steps); per-run ratio median "
          f"{statistics.median(ratios):.2f} (target <= 1.10)")
    print(f"  page {statistics.median(p['page_hz'] for p in pages):.1f} updates/s "
          f"(target >= 5), {statistics.median(p['drawn'] for p in pages):.0f} tracks drawn, "
          f"i24-web {statistics.median(p['web_cpu'] for p in pages):.0f} %, the viewer "
          f"({args.viewer}) {statistics.median(p['viewer_cpu'] for p in pages):.0f} % of a "
          "core")
    viewer = args.viewer + (f", nice {args.chromium_nice}" if args.viewer == "chromium" else "")
    figure(closed_all, open_all, viewer, args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())

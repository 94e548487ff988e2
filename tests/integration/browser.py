"""The page tests' helpers: a free port, a server process waited for, headless Chromium
(Debian's chromium and chromedriver, driven by Selenium)."""

from __future__ import annotations

import os
import socket
import subprocess
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

__all__ = ["CHROMIUM", "DRIVER", "free_port", "headless_chromium", "serving"]

CHROMIUM, DRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
#: as the machine's notes run it: no background traffic (the network is closed)
FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1300,1100")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def serving(argv: Sequence[str], port: int, timeout_s: float = 60.0
            ) -> Iterator[subprocess.Popen[str]]:
    """Run ``argv`` until the block ends, once it accepts connections on 127.0.0.1:port."""
    proc = subprocess.Popen(list(argv), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert proc.poll() is None, proc.communicate()[1]
            assert time.monotonic() < deadline, f"{argv[0]} not serving on {port}"
            time.sleep(0.2)
        yield proc
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def headless_chromium(profile: Path) -> Iterator[Any]:
    """A Selenium Chrome driver of Debian's Chromium, its network log on; skips where
    Chromium, ChromeDriver or Selenium is missing."""
    webdriver = pytest.importorskip("selenium.webdriver")
    if not (os.path.exists(CHROMIUM) and os.path.exists(DRIVER)):
        pytest.skip("Debian's chromium and chromium-driver are not installed (make test "
                    "installs them where apt-get can)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    try:
        yield driver
    finally:
        driver.quit()

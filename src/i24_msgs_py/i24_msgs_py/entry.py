"""Console-script entry points of the long-running tools: the stop-signal handlers go in
before the tool's module (rclpy, numpy, ...) is even imported, so a SIGINT / SIGTERM right
after start is honoured (:mod:`i24_msgs_py.signals`).  Stdlib imports only."""

from __future__ import annotations

import importlib

from i24_msgs_py.signals import install_stop_signals

__all__ = ["launch", "play", "record"]


def _run(module: str, hard_second: bool) -> int:
    install_stop_signals(hard_second=hard_second)
    return int(importlib.import_module(module).main())


def record() -> int:
    """``i24-record`` (a second signal closes the bag at once: polled, not fatal)."""
    return _run("i24_msgs_py.nodes.record", hard_second=False)


def play() -> int:
    """``i24-play`` (a second signal kills)."""
    return _run("i24_msgs_py.nodes.play", hard_second=True)


def launch() -> int:
    """``i24-launch`` (a second signal is forwarded as SIGTERM: polled)."""
    return _run("i24_msgs_py.nodes.launch", hard_second=False)

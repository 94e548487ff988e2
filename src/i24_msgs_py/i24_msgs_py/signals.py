"""SIGINT / SIGTERM for long-running tools: the first one is always honoured, the second stops.

Stdlib only, so an entry point installs it before its heavy imports (rclpy, numpy):

* first signal: :attr:`StopSignals.requested` becomes true; inside
  :meth:`StopSignals.interrupting` (start-up: node construction, waits) it also raises
  :class:`Interrupted` at once, so a Ctrl-C during start-up is never lost or deferred.
* second signal: with ``hard_second`` the process dies of it at once (the default action,
  even while it is blocked in C code); otherwise :attr:`StopSignals.urgent` becomes true for
  a tool that polls it (the recorder: it stops draining and closes its bag), and a third
  signal kills.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["STOP_SIGNALS", "Interrupted", "StopSignals", "install_stop_signals"]

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """A stop signal arrived inside :meth:`StopSignals.interrupting` (start-up).

    A ``BaseException``, as ``KeyboardInterrupt``, so ``except Exception`` does not swallow it.
    """


class StopSignals:
    """What the stop signals said so far; see the module docstring."""

    def __init__(self, hard_second: bool = True) -> None:
        self.hard_second = hard_second
        self.count = 0
        self.last_signal: int | None = None
        self._interrupting = 0

    @property
    def requested(self) -> bool:
        """A first signal arrived: stop cleanly."""
        return self.count >= 1

    @property
    def urgent(self) -> bool:
        """A second signal arrived: stop now, skip draining."""
        return self.count >= 2

    def handle(self, signum: int, _frame: object = None) -> None:
        """The signal handler (installed by :func:`install_stop_signals`)."""
        self.count += 1
        self.last_signal = signum
        if self.count >= (1 if self.hard_second else 2):
            _default_dispositions()  # the next signal acts at once, whatever Python is doing
        if self._interrupting:
            raise Interrupted(signum)

    @contextmanager
    def interrupting(self) -> Iterator[None]:
        """While inside, a stop signal raises :class:`Interrupted` (also one already seen)."""
        if self.requested:
            raise Interrupted(self.last_signal)
        self._interrupting += 1
        try:
            yield
        finally:
            self._interrupting -= 1

    def sleep(self, seconds: float, step: float = 0.05) -> bool:
        """Sleep up to ``seconds``; return early (True) once a stop is requested."""
        deadline = time.monotonic() + seconds
        while not self.requested:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            time.sleep(min(step, left))
        return True


_installed: StopSignals | None = None


def install_stop_signals(hard_second: bool | None = None) -> StopSignals:
    """Install the handlers for SIGINT and SIGTERM once per process and return the state.

    A later call returns the same object (so a tool's ``main`` installs early and its inner
    code picks it up); ``hard_second`` given then updates the policy.  Main thread only.
    """
    global _installed
    if _installed is None:
        _installed = StopSignals(True if hard_second is None else hard_second)
        for sig in STOP_SIGNALS:
            signal.signal(sig, _installed.handle)
    elif hard_second is not None:
        _installed.hard_second = hard_second
    return _installed


def _default_dispositions() -> None:
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)

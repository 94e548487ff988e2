"""Shared CLI plumbing: user errors print one line and exit non-zero, never a traceback."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

from i24_msgs_py.env import configure_ros_environment
from i24_msgs_py.errors import I24Error
from i24_msgs_py.signals import Interrupted

__all__ = ["EXIT_USER_ERROR", "one_line", "run_cli"]

EXIT_USER_ERROR = 2


def one_line(exc: BaseException) -> str:
    """The error's message on one line: its lines, stripped, joined by ``"; "``."""
    return "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())


def run_cli(prog: str, main: Callable[[Sequence[str] | None], int],
            argv: Sequence[str] | None = None) -> int:
    """Run ``main(argv)`` with the ROS environment defaults; map user errors to exit code 2.

    ``I24Error``, ``OSError`` and ``ValueError`` (bad files, fields, parameters) print
    ``prog: error: ...`` on one line (:func:`one_line`); ``KeyboardInterrupt`` exits 130;
    a stop signal during start-up (:class:`~i24_msgs_py.signals.Interrupted`) exits 0 with
    one line.  Programming errors still raise.
    """
    configure_ros_environment()
    try:
        return int(main(argv) or 0)
    except (I24Error, OSError, ValueError) as exc:
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        return 130
    except Interrupted:
        print(f"{prog}: stopped during start-up", file=sys.stderr)
        return 0

"""The executors a node (or a composed process) spins on, chosen by name.

Measured with ``bench/bench_graph.py`` (README, "The live graph at scale"): rclpy's
``SingleThreadedExecutor`` rebuilds its wait set in Python for every callback, about
160 us of CPU per message on a process with 294 subscriptions (and ~0.14 core idle);
Jazzy's ``EventsExecutor`` (``rclpy.experimental``, dispatched from C++) costs ~30 us a
message, so it is the default.  ``multi`` is rclpy's ``MultiThreadedExecutor`` (callbacks
on a thread pool, serialized by the GIL anyway), kept for comparison.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from i24_msgs_py.errors import ConfigError

if TYPE_CHECKING:
    from rclpy.executors import Executor

__all__ = ["DEFAULT_EXECUTOR", "EXECUTORS", "make_executor"]

#: executor names, for the ``executor`` parameter and ``i24-launch --executor``
EXECUTORS = ("events", "single", "multi")
DEFAULT_EXECUTOR = "events"


def make_executor(name: str, **kwargs: Any) -> Executor:
    """A new executor: ``events`` (rclpy.experimental.EventsExecutor), ``single`` or
    ``multi``; ``kwargs`` go to its constructor (e.g. ``context``).  rclpy is imported
    here, so the launcher can name the choices without loading it."""
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    if name == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(**kwargs)
    if name == "single":
        return SingleThreadedExecutor(**kwargs)
    if name == "multi":
        return MultiThreadedExecutor(**kwargs)
    raise ConfigError(f"unknown executor {name!r}; known: {', '.join(EXECUTORS)}")

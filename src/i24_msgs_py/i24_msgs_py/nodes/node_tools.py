"""Helpers every i24 node uses: declared, range-checked parameters; /diagnostics counters;
a main() that spins a node on the executor its ``executor`` parameter names
(:mod:`i24_msgs_py.nodes.executors`) with clean SIGINT/SIGTERM handling
(:mod:`i24_msgs_py.signals`)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from i24_msgs_py.convert import from_msg
from i24_msgs_py.env import configure_ros_environment
from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.executors import DEFAULT_EXECUTOR, EXECUTORS, make_executor
from i24_msgs_py.signals import Interrupted, StopSignals, install_stop_signals
from i24_msgs_py.topics import DIAGNOSTICS_TOPIC

__all__ = ["Diagnostics", "ParameterError", "declare", "run_node"]

N = TypeVar("N", bound=Node)


class ParameterError(I24Error):
    """A node parameter has an invalid value; the message names it and its valid range."""


def declare(node: Node, name: str, default: Any, description: str,
            value_range: tuple[float, float] | None = None,
            choices: Sequence[str] | None = None) -> Any:
    """Declare a parameter with a descriptor (and range), return its value or refuse it."""
    descriptor = ParameterDescriptor(description=description)
    where = ""
    if value_range is not None:
        lo, hi = value_range
        if isinstance(default, int) and not isinstance(default, bool):
            descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi),
                                                     step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                                  to_value=float(hi))]
        where = f" (valid range {lo} .. {hi})"
    if choices:
        descriptor.additional_constraints = f"one of: {', '.join(choices)}"
        where = f" (one of: {', '.join(choices)})"
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except (InvalidParameterValueException, ParameterException) as exc:
        raise ParameterError(f"node {node.get_name()}: parameter '{name}' is invalid{where}: "
                             f"{exc}") from None
    if choices and value not in choices:
        raise ParameterError(f"node {node.get_name()}: parameter '{name}' = {value!r} is not "
                             f"one of {', '.join(choices)}")
    return value


class Diagnostics:
    """Counters and latencies of a node, published on /diagnostics at ``rate_hz``."""

    def __init__(self, node: Node, rate_hz: float = 1.0) -> None:
        self.node = node
        self.counts: dict[str, int] = {}
        self.latencies_ms: list[float] = []
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        node.create_timer(1.0 / rate_hz, self.publish)

    def count(self, key: str, n: int = 1) -> None:
        self.counts[key] = self.counts.get(key, 0) + int(n)

    def latency_from(self, stamp_ns: int) -> None:
        """Record the delay from a message's capture stamp to now."""
        self.latencies_ms.append((time.time_ns() - stamp_ns) / 1e6)
        if len(self.latencies_ms) > 10_000:
            del self.latencies_ms[:5_000]

    def values(self) -> dict[str, str]:
        out = {k: str(v) for k, v in sorted(self.counts.items())}
        if self.latencies_ms:
            lat = np.array(self.latencies_ms)
            out["latency_p50_ms"] = f"{np.percentile(lat, 50):.1f}"
            out["latency_p99_ms"] = f"{np.percentile(lat, 99):.1f}"
        return out

    def publish(self) -> None:
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.node.get_name(),
                                  message="running", hardware_id="i24",
                                  values=[KeyValue(key=k, value=v)
                                          for k, v in self.values().items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)


def stop_on_signals() -> Callable[[], bool]:
    """Install the SIGINT / SIGTERM handlers; the returned function tells whether one arrived."""
    stop = install_stop_signals()
    return lambda: stop.requested


def decode_counted(msg: Any, diag: Diagnostics,
                   decode: Callable[[Any], Any] = from_msg) -> Any | None:
    """``decode(msg)`` (default ``from_msg``; a raw message's CDR decoder, e.g.
    ``i24_msgs_py.cdr.decode_tracks``), or None with the message counted as ``malformed``
    and logged."""
    try:
        return decode(msg)
    except I24Error as exc:
        diag.count("malformed")
        diag.node.get_logger().warning(f"dropped a malformed message: {exc}")
        return None


def run_node(prog: str, factory: Callable[[], N], argv: Sequence[str] | None = None,
             on_shutdown: Callable[[N], None] | None = None,
             done: Callable[[N], bool] | None = None) -> int:
    """Init rclpy with ``argv`` (``--ros-args`` included), build the node, spin until SIGINT or
    SIGTERM (or until ``done(node)``, for a node that ends by itself), call ``on_shutdown``,
    shut down.  A bad parameter exits 2 with one line.

    The signal handlers go in first: a signal during ``rclpy.init`` or the node's construction
    (its waits included) ends the start-up at once with exit code 0; a second signal kills
    the process at once (even inside ``on_shutdown``)."""
    stop = install_stop_signals()
    configure_ros_environment()
    rclpy.init(args=list(sys.argv if argv is None else argv),
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        with stop.interrupting():
            node = factory()
            executor = make_executor(declare(
                node, "executor", DEFAULT_EXECUTOR, "what spins the node: events (rclpy's "
                "EventsExecutor), single or multi (Single/MultiThreadedExecutor)",
                choices=EXECUTORS))
    except Interrupted:
        rclpy.try_shutdown()
        print(f"{prog}: stopped during start-up", file=sys.stderr)
        return 0
    except I24Error as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        _spin(node, executor, stop, on_shutdown, done)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _spin(node: N, executor: Executor, stop: StopSignals,
          on_shutdown: Callable[[N], None] | None,
          done: Callable[[N], bool] | None) -> None:
    executor.add_node(node)
    try:
        while not stop.requested and not (done is not None and done(node)):
            executor.spin_once(timeout_sec=0.05)
        if on_shutdown is not None:
            on_shutdown(node)
        for _ in range(20):  # let the last publications go out
            executor.spin_once(timeout_sec=0.01)
    except ExternalShutdownException:
        pass


def wait_for_subscriptions(topics: Sequence[str], timeout_s: float = 60.0,
                           settle_s: float = 1.5, subscribers: int = 1,
                           publishers: int = 1) -> bool:
    """Block until every topic has ``subscribers`` subscribers and ``publishers``
    publishers on the graph (every link of a pipeline, recorder included), then ``settle_s``
    more: the graph shows endpoints a little before they have matched each other.  So a
    replay started next loses nothing.  Uses its own rclpy context."""
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    node = rclpy.create_node("i24_wait_for_subscriptions", context=context)
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(node.count_subscribers(t) >= subscribers
                   and node.count_publishers(t) >= publishers for t in topics):
                time.sleep(settle_s)
                return True
            time.sleep(0.05)
        return False
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)

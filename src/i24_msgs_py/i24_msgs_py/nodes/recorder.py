"""The recorder node of ``i24-record``: raw subscriptions straight into a :class:`BagWriter`.

Raw subscriptions hand the CDR bytes to the writer (no deserialization).  Topics are given by
name, by regex or all; new matching topics are picked up while recording.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from i24_msgs_py.bag import BagWriter
from i24_msgs_py.errors import UnknownTypeError
from i24_msgs_py.nodes.ros_types import adapted_subscription_qos, message_class

__all__ = ["Recorder", "drain"]

_HIDDEN = {"/rosout", "/parameter_events"}


class Recorder(Node):
    """Subscribes raw to matching topics and appends each message to a :class:`BagWriter`."""

    def __init__(self, writer: BagWriter, topics: Sequence[str], pattern: str | None,
                 record_all: bool, discovery_period: float = 0.2) -> None:
        super().__init__("i24_recorder")
        self.writer = writer
        self._topics = set(topics)
        self._regex = re.compile(pattern) if pattern else None
        self._all = record_all
        self._subs: dict[str, object] = {}
        self._skipped: set[str] = set()
        self.discover()
        self._discovery = self.create_timer(discovery_period, self.discover)

    def stop_discovery(self) -> None:
        """Cancel the discovery timer (before draining: its ticks are not messages)."""
        self._discovery.cancel()

    def _wanted(self, topic: str) -> bool:
        if topic in self._topics:
            return True
        if self._regex is not None and self._regex.search(topic):
            return True
        return self._all and topic not in _HIDDEN

    def discover(self) -> None:
        """Subscribe to every wanted topic that has appeared since the last call."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or not self._wanted(topic):
                continue
            msgtype = types[0]
            try:
                cls = message_class(msgtype)
                self.writer.add_topic(topic, msgtype)
            except UnknownTypeError as exc:
                self.get_logger().warning(f"not recording {topic}: {exc}")
                self._skipped.add(topic)
                continue
            qos = adapted_subscription_qos(self, topic)
            self._subs[topic] = self.create_subscription(
                cls, topic, self._callback_for(topic), qos, raw=True)
            self.get_logger().info(f"recording {topic} [{msgtype}]")

    def _callback_for(self, topic: str) -> Callable[[bytes], None]:
        write, clock = self.writer.write_raw, time.time_ns

        def callback(data: bytes) -> None:
            write(topic, clock(), data)

        return callback

    @property
    def recorded_topics(self) -> list[str]:
        return sorted(self._subs)


def drain(executor: SingleThreadedExecutor, writer: BagWriter, limit_s: float,
          urgent: Callable[[], bool], quiet_s: float = 0.2) -> float:
    """Write what is still queued until no message has arrived for ``quiet_s`` seconds, at
    most ``limit_s`` seconds (whatever the traffic), or until ``urgent()``.  Returns the time
    it took.

    Only messages count (``writer.count``), so a still-running publisher keeps the drain going
    (up to the limit) but nothing else does."""
    start = time.monotonic()
    last, count = start, writer.count
    while not urgent():
        now = time.monotonic()
        if now - last >= quiet_s or now - start >= limit_s:
            break
        executor.spin_once(timeout_sec=min(0.02, max(0.0, start + limit_s - now)))
        writer.flush_if_due()
        if writer.count != count:
            last, count = time.monotonic(), writer.count
    return time.monotonic() - start

"""``i24-record``: record topics into a rosbag2 folder (stands in for ``ros2 bag record``).

Raw subscriptions hand the CDR bytes straight to the writer (no deserialization).  Topics are
given by name, by regex (``-e``) or all (``-a``); new matching topics are picked up while
recording.  SIGINT / SIGTERM close the bag cleanly: everything received is written.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
import time
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from i24_msgs_py.bag import BagWriter
from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error, UnknownTypeError
from i24_msgs_py.nodes.ros_types import adapted_subscription_qos, message_class

__all__ = ["Recorder", "main"]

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

    def _callback_for(self, topic: str):
        write, clock = self.writer.write_raw, time.time_ns

        def callback(data: bytes) -> None:
            write(topic, clock(), data)

        return callback

    @property
    def recorded_topics(self) -> list[str]:
        return sorted(self._subs)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="i24-record", description=__doc__.split("\n\n")[0])
    p.add_argument("topics", nargs="*", help="topic names to record")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("-e", "--regex", help="record topics matching this regular expression")
    p.add_argument("-o", "--output", type=Path, help="bag folder to create "
                   "(default: rosbag2_YYYY_MM_DD-HH_MM_SS)")
    p.add_argument("--max-duration", type=float, default=0.0,
                   help="stop after this many seconds (0 = until SIGINT/SIGTERM)")
    p.add_argument("--no-compress", action="store_true", help="no zstd chunk compression")
    return p


def _record(argv: Sequence[str] | None) -> int:
    full = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(remove_ros_args(["prog", *full])[1:])  # --ros-args: rclpy's
    if not (args.topics or args.all or args.regex):
        raise I24Error("nothing to record: give topic names, -e REGEX or -a")
    if args.regex:
        try:
            re.compile(args.regex)
        except re.error as exc:
            raise I24Error(f"--regex {args.regex!r}: {exc}") from None
    out = args.output or Path(datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    stop = {"flag": False}

    def on_signal(signum: int, _frame: object) -> None:
        stop["flag"] = True

    rclpy.init(args=["prog", *full], signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    writer = BagWriter(out, compress=not args.no_compress)
    try:
        node = Recorder(writer, args.topics, args.regex, args.all)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + args.max_duration if args.max_duration > 0 else None
        print(f"i24-record: recording into {out}", flush=True)
        while not stop["flag"] and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.05)
        node.stop_discovery()
        _drain(executor, writer)
        topics = node.recorded_topics
        node.destroy_node()
    finally:
        writer.close()
        rclpy.try_shutdown()
    print(f"i24-record: wrote {writer.count} messages on {len(topics)} topics to {out}",
          flush=True)
    return 0


def _drain(executor: SingleThreadedExecutor, writer: BagWriter, quiet: float = 0.2) -> None:
    """Write what is still queued until no message has arrived for ``quiet`` seconds.

    Only messages count (``writer.count``), so a still-running publisher keeps the drain going
    but nothing else does."""
    last, count = time.monotonic(), writer.count
    while time.monotonic() - last < quiet:
        executor.spin_once(timeout_sec=0.02)
        if writer.count != count:
            last, count = time.monotonic(), writer.count


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-record``."""
    return run_cli("i24-record", _record, argv)


if __name__ == "__main__":
    sys.exit(main())

"""``i24-record``: record topics into a rosbag2 folder (stands in for ``ros2 bag record``).

Raw subscriptions hand the CDR bytes straight to the writer (no deserialization).  Topics are
given by name, by regex (``-e``) or all (``-a``); new matching topics are picked up while
recording.  A chunk is closed and flushed to the file at least every ``--flush-s`` (so a
SIGKILL loses at most that much; ``i24-bag reindex`` reopens such a bag).  The first SIGINT /
SIGTERM, at any moment (start-up too), stops recording: what is still queued is written for
at most ``--drain-s`` and the bag is closed; a second one skips the drain and closes at once
(exit code 130).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error
from i24_msgs_py.signals import StopSignals, install_stop_signals

if TYPE_CHECKING:
    from i24_msgs_py.bag import BagWriter

__all__ = ["main"]

PROG = "i24-record"
EXIT_URGENT = 130


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("topics", nargs="*", help="topic names to record")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("-e", "--regex", help="record topics matching this regular expression")
    p.add_argument("-o", "--output", type=Path, help="bag folder to create "
                   "(default: rosbag2_YYYY_MM_DD-HH_MM_SS)")
    p.add_argument("--max-duration", type=float, default=0.0,
                   help="stop after this many seconds (0 = until SIGINT/SIGTERM)")
    p.add_argument("--no-compress", action="store_true", help="no zstd chunk compression")
    p.add_argument("--flush-s", type=float, default=1.0, metavar="S",
                   help="close a chunk and flush it to the file at least every S seconds "
                        "(default 1)")
    p.add_argument("--drain-s", type=float, default=2.0, metavar="S",
                   help="on stop, write queued messages for at most S seconds (default 2)")
    return p


def _arguments(full: list[str]) -> argparse.Namespace:
    from rclpy.utilities import remove_ros_args

    args = _parser().parse_args(remove_ros_args(["prog", *full])[1:])  # --ros-args: rclpy's
    if not (args.topics or args.all or args.regex):
        raise I24Error("nothing to record: give topic names, -e REGEX or -a")
    if args.regex:
        try:
            re.compile(args.regex)
        except re.error as exc:
            raise I24Error(f"--regex {args.regex!r}: {exc}") from None
    if not args.flush_s > 0:
        raise I24Error(f"--flush-s must be > 0, got {args.flush_s}")
    if args.drain_s < 0:
        raise I24Error(f"--drain-s must be >= 0, got {args.drain_s}")
    return args


def _record(argv: Sequence[str] | None) -> int:
    stop = install_stop_signals(hard_second=False)
    full = list(sys.argv[1:] if argv is None else argv)
    args = _arguments(full)
    if stop.requested:
        print(f"{PROG}: stopped before recording; no bag written", flush=True)
        return 0
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from i24_msgs_py.bag import BagWriter

    out = args.output or Path(datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
    rclpy.init(args=["prog", *full], signal_handler_options=SignalHandlerOptions.NO)
    try:
        writer = BagWriter(out, compress=not args.no_compress, flush_s=args.flush_s)
        try:
            topics, drained = _run(writer, args, stop, out)
        finally:
            writer.close()
    finally:
        rclpy.try_shutdown()
    how = "stopped at once (second signal): " if stop.urgent else ""
    print(f"{PROG}: {how}wrote {writer.count} messages on {len(topics)} topics to {out} "
          f"(drained {drained:.2f} s)", flush=True)
    return EXIT_URGENT if stop.urgent else 0


def _run(writer: BagWriter, args: argparse.Namespace, stop: StopSignals, out: Path
         ) -> tuple[list[str], float]:
    """Spin the recorder until stopped, drain, destroy it; (topics, drain seconds)."""
    from rclpy.executors import SingleThreadedExecutor

    from i24_msgs_py.nodes.recorder import Recorder, drain

    node = Recorder(writer, args.topics, args.regex, args.all)
    try:
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + args.max_duration if args.max_duration > 0 else None
        print(f"{PROG}: recording into {out}", flush=True)
        while not stop.requested and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.05)
            writer.flush_if_due()
        node.stop_discovery()
        drained = drain(executor, writer, args.drain_s, lambda: stop.urgent)
        return node.recorded_topics, drained
    finally:
        node.destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-record``: the signal handlers go in before anything heavy."""
    install_stop_signals(hard_second=False)
    return run_cli(PROG, _record, argv)


if __name__ == "__main__":
    sys.exit(main())

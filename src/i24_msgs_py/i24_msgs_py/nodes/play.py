"""``i24-play``: publish a bag's topics with their original timing (``ros2 bag play``).

Messages go out as the raw CDR bytes stored in the bag, in file order, each at its recorded
log time scaled by ``--rate``.  ``--clock`` also publishes the bag time on ``/clock``.
``--video DIR`` plays an I24V release's ``video/`` folder instead, like a bag of its cameras'
``/i24/<cam>/image/compressed`` topics (:class:`~i24_msgs_py.nodes.player.VideoFolder`).
``--redactions FILE`` fills the file's virtual masks black in every camera image before it
goes out (the source's mask: no unmasked pixel reaches a topic).  A truncated bag or a
chunk that fails its CRC is reported (``--strict``: refused).  The first
SIGINT / SIGTERM, at any moment (start-up too), stops playing cleanly; a second one kills.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error
from i24_msgs_py.signals import install_stop_signals

if TYPE_CHECKING:
    from i24_msgs_py.nodes.player import Player, PlayOptions, VideoFolder

__all__ = ["PlayOptions", "Player", "VideoFolder", "main"]

PROG = "i24-play"
_ACK_TIMEOUT_S = 5.0


def __getattr__(name: str) -> Any:
    """``PlayOptions``, ``Player`` and ``VideoFolder`` live in :mod:`.player` (rclpy), loaded
    on first use so that this entry point installs its signal handlers before rclpy loads."""
    if name in ("PlayOptions", "Player", "VideoFolder"):
        from i24_msgs_py.nodes import player

        return getattr(player, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("bag", type=Path, nargs="?", help="rosbag2 folder or .mcap file")
    p.add_argument("--video", type=Path, metavar="DIR",
                   help="play an I24V release's video/ folder (PXXCXX_<ns>.mkv) instead")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="playback speed factor")
    p.add_argument("--start", "--start-offset", dest="start", type=float, default=0.0,
                   help="start this many seconds into the bag")
    p.add_argument("--duration", "--playback-duration", dest="duration", type=float,
                   default=0.0, help="play this many seconds of bag time (0 = all)")
    p.add_argument("-l", "--loop", action="store_true", help="loop playback")
    p.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0, metavar="HZ",
                   help="publish /clock at HZ (default 40 when given)")
    p.add_argument("--topics", nargs="+", default=(), help="only these topics")
    p.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                   help="wait up to S seconds until every topic has a subscriber")
    p.add_argument("--subscribers", type=int, default=1, metavar="N",
                   help="with --wait-for-subscribers: until every topic has N (default 1)")
    p.add_argument("--start-at", type=float, default=0.0, metavar="EPOCH_S",
                   help="start at this wall-clock time (s since the epoch; after the wait "
                   "for subscribers): players on several hosts start together")
    p.add_argument("--redactions", type=Path, metavar="FILE", help="fill the virtual masks "
                   "of this redactions file black in every camera image before it is "
                   "published (i24_redact; seed App. 8)")
    p.add_argument("--strict", action="store_true", help="refuse a truncated bag or a chunk "
                   "that fails its CRC (default: play what is readable and warn)")
    return p


def _play(argv: Sequence[str] | None) -> int:
    stop = install_stop_signals()
    from rclpy.utilities import remove_ros_args

    full = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(remove_ros_args(["prog", *full])[1:])  # --ros-args: rclpy's
    if (args.bag is None) == (args.video is None):
        raise I24Error("give either a BAG or --video DIR")
    if args.strict and args.video:
        raise I24Error("--strict applies to a BAG, not to --video")
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from i24_msgs_py.bag import BagReader
    from i24_msgs_py.nodes.player import MaskedBag, Player, PlayOptions, VideoFolder

    options = PlayOptions(rate=args.rate, start_offset=args.start, duration=args.duration,
                          loop=args.loop, clock_hz=args.clock, topics=tuple(args.topics),
                          wait_for_subscribers=args.wait_for_subscribers,
                          subscribers=args.subscribers, start_at=args.start_at)
    rclpy.init(args=["prog", *full], signal_handler_options=SignalHandlerOptions.NO)
    try:
        with stop.interrupting():
            masks, masked = _virtual_masks(args.redactions) if args.redactions else (None, [])
            reader: Any = (VideoFolder(args.video, at_source=masks) if args.video
                           else BagReader(args.bag, strict=args.strict))
            if masks is not None and args.bag is not None:
                reader = MaskedBag(reader, masks, masked)
            player = Player(reader, options, lambda: stop.requested)
        _run(player)
    finally:
        rclpy.try_shutdown()
    for problem in reader.problems:
        print(f"{PROG}: warning: {problem}", file=sys.stderr)
    print(f"{PROG}: published {player.published} messages from {reader.path}", flush=True)
    return 0


def _virtual_masks(path: Path) -> tuple[Any, list[str]]:
    """The frame hook that fills the file's virtual masks, and the cameras that have any
    (i24_redact, a package above this one: loaded only when asked for)."""
    from i24_redact.polygons import read_redactions
    from i24_redact.redactor import Redactor

    plan = read_redactions(path)
    return Redactor(plan=plan).mask, [c for c in plan.cameras() if plan.for_camera(c).masks]


def _run(player: Player) -> None:
    """Wait for subscribers (if asked), play, wait for the acknowledgements."""
    try:
        if (player.options.wait_for_subscribers and not player.wait_for_subscribers()
                and not player.stopped):
            print(f"{PROG}: warning: not every topic has a subscriber; playing anyway",
                  file=sys.stderr)
        late = time.time() - player.options.start_at
        if player.options.start_at and late > 0:
            print(f"{PROG}: warning: started {late:.2f} s after --start-at", file=sys.stderr)
        while not player.stopped and time.time() < player.options.start_at:
            time.sleep(min(0.01, player.options.start_at - time.time()))
        player.play()
        player.wait_for_acks(timeout_s=_ACK_TIMEOUT_S)
    finally:
        player.destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-play``: the signal handlers go in before anything heavy."""
    install_stop_signals()
    return run_cli(PROG, _play, argv)


if __name__ == "__main__":
    sys.exit(main())

"""``i24-redact BAG|VIDEO_DIR --out OUT [--polygons FILE] [--boxes detections|truth]
[--boxes-bag BAG]``.

Redacts every camera image of a recorded bag (:mod:`i24_redact.redact_bag`) or every frame
of an I24V release's ``video/`` folder (:mod:`i24_redact.redact_video`): licence plates from
the boxes of the same frame (the input bag's, or ``--boxes-bag``'s), the virtual masks and
the time-ranged polygons of the redactions file (:mod:`i24_redact.polygons`; ``i24-i24v
import`` writes one from the release's ``final_redactions.cpkl``).  Prints what it covered,
per camera and in total.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import ConfigError
from i24_redact.bridging import BridgeConfig
from i24_redact.plates import PlateConfig
from i24_redact.polygons import RedactionPlan, read_redactions
from i24_redact.redact_bag import BOX_SOURCES, redact_bag
from i24_redact.redact_video import is_video_folder, redact_videos
from i24_redact.redactor import PLATE_FILLS, Redactor, RedactorConfig

__all__ = ["main"]

PROG = "i24-redact"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("source", type=Path, help="rosbag2 folder or .mcap file with camera "
                   "images, or a release's video/ folder (PXXCXX_<ns>.mkv)")
    p.add_argument("--out", type=Path, required=True,
                   help="the redacted bag or video folder (a new folder)")
    p.add_argument("--polygons", type=Path, help="redactions file (JSON: masks and "
                   "time-ranged polygons per camera)")
    p.add_argument("--boxes", choices=sorted(BOX_SOURCES), default="detections",
                   help="the plates' boxes: the detector's (default) or the simulator's truth")
    p.add_argument("--boxes-bag", type=Path, help="take the boxes from this bag (a video "
                   "folder's plates need one; default for a bag: the bag itself)")
    p.add_argument("--no-plates", action="store_true", help="masks and polygons only")
    p.add_argument("--no-bridge", action="store_true", help="only each frame's own boxes "
                   "(default: also cover vehicles missed in one frame between two found)")
    p.add_argument("--margin-ft", type=float, default=PlateConfig().margin_ft,
                   help="grow each plate by this on every side (ft)")
    p.add_argument("--margin-px", type=float, default=PlateConfig().margin_px,
                   help="then by this (px)")
    p.add_argument("--jpeg-quality", type=int, default=RedactorConfig().jpeg_quality)
    p.add_argument("--plate-fill", choices=PLATE_FILLS, default=RedactorConfig().plate_fill,
                   help="cover plates black (the seed's) or with the colour around them")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _run(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    plan = read_redactions(args.polygons) if args.polygons else RedactionPlan()
    try:
        config = RedactorConfig(plates=not args.no_plates, jpeg_quality=args.jpeg_quality,
                                plate_fill=args.plate_fill,
                                plate=PlateConfig(margin_ft=args.margin_ft,
                                                  margin_px=args.margin_px))
    except ConfigError as exc:
        raise ConfigError(f"bad option: {exc}") from None
    bridge = None if args.no_bridge else BridgeConfig()
    if is_video_folder(args.source):
        done = redact_videos(args.source, args.out, Redactor(config, plan), args.boxes_bag,
                             args.boxes, bridge, progress=not args.quiet)
    else:
        done = redact_bag(args.source, args.out, Redactor(config, plan), args.boxes,
                          progress=not args.quiet, bridge=bridge, boxes_bag=args.boxes_bag)
    for cam, counts in sorted(done.per_camera.items()):
        print(f"{cam}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    totals = done.totals()
    print(f"{PROG}: {done.images} images redacted ({totals['plates']} plates, "
          f"{totals['masks']} masks, {totals['polygons_blurred']} blurred and "
          f"{totals['polygons_filled']} filled polygons) -> {done.out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-redact``."""
    return run_cli(PROG, _run, argv)


if __name__ == "__main__":
    sys.exit(main())

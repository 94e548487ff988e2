"""``i24-sim SCENARIO.yaml --seed N --out BAG``: generate a synthetic scenario deterministically."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from i24_msgs_py.cli import run_cli
from i24_msgs_py.cli_args import number
from i24_msgs_py.errors import I24Error
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="i24-sim", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", type=Path, nargs="?", help="scenario YAML (default: built-in)")
    p.add_argument("--seed", type=number(int, lo=0, hi=2**31 - 1), default=0,
                   help="random seed (default 0)")
    p.add_argument("--out", type=Path, required=True, help="output folder (must not exist)")
    p.add_argument("--duration", type=number(lo=0, lo_open=True, hi=24 * 3600.0),
                   help="override duration_s")
    p.add_argument("--no-render", action="store_true", help="skip the camera frames")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--export-i24v", type=Path, metavar="DIR",
                   help="also write the scenario in the I-24 Video release's layout (videos, "
                        "homographies, detections, GPS, redactions) into DIR")
    return p


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    overrides: dict[str, object] = {}
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    if args.no_render:
        overrides["render"] = {"enabled": False}
    scenario = load_scenario(args.scenario, **overrides)
    if args.export_i24v is not None and args.export_i24v.exists():
        raise I24Error(f"{args.export_i24v}: exists already; not overwriting")
    result = generate(scenario, args.seed, args.out, progress=not args.quiet)
    secs = ", ".join(f"{k} {v:.1f} s" for k, v in result.seconds.items())
    print(f"i24-sim: wrote {result.path}: {result.frames} frames x {result.cameras} cameras, "
          f"{result.detections} detections, {result.truth_boxes} truth boxes, "
          f"{result.traffic.vehicles} vehicles ({secs})")
    if args.export_i24v is not None:
        from i24_i24v.release_writer import write_release

        w = write_release(args.out, args.export_i24v, progress=not args.quiet)
        print(f"i24-sim: wrote the release layout {args.export_i24v}: {w.sides} sides, "
              f"{w.detections} detections, {w.gps_rows} GPS states, {w.videos} videos "
              f"({w.frames} frames); import it with --time-origin-ns {w.origin_ns}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-sim``."""
    return run_cli("i24-sim", _main, argv)


if __name__ == "__main__":
    sys.exit(main())

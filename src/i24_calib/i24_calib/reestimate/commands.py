"""``i24-calib reestimate`` and ``i24-calib drift-report`` (registered by :mod:`i24_calib.cli`).

    i24-calib reestimate BAG --method M --out SERIES [--calibration DIR] [--side NAME ...]
    i24-calib drift-report BAG --series NAME=SERIES ... --out DIR [--every S]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from i24_calib.calibration import Calibration
from i24_calib.reestimate.metrics import TrueCameras
from i24_calib.reestimate.pipeline import METHODS, reestimate
from i24_calib.reestimate.report import drift_curves, write_report
from i24_calib.reestimate.series import read_series, write_series
from i24_msgs_py.arrays import HomographyRecord
from i24_msgs_py.errors import BagError, I24Error

__all__ = ["add_parsers", "cmd_drift_report", "cmd_reestimate"]


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add the two subcommands to ``i24-calib``'s parser."""
    re_ = sub.add_parser("reestimate", help="re-estimate a bag's homographies (App. 2)")
    re_.add_argument("bag", type=Path, help="bag with /i24/<cam>/image/compressed frames")
    re_.add_argument("--method", choices=METHODS, required=True)
    re_.add_argument("--out", type=Path, required=True,
                     help="series bag to write (the homography service's 'series')")
    re_.add_argument("--calibration", type=Path,
                     help="reference calibration with labeled points (default: BAG/calibration)")
    re_.add_argument("--side", action="append", help="only these camera-sides (repeatable)")
    re_.add_argument("--stats", type=Path, help="write per-side instants and rejects as JSON")
    re_.add_argument("--quiet", action="store_true", help="no progress bars")
    rep = sub.add_parser("drift-report", help="Full Drift of series against a simulated "
                                              "bag's true cameras, with plots")
    rep.add_argument("bag", type=Path, help="simulated bag (with truth.npz)")
    rep.add_argument("--series", action="append", default=[], metavar="NAME=BAG",
                     help="a series to evaluate (repeatable); the reference is always added")
    rep.add_argument("--calibration", type=Path, help="default: BAG/calibration")
    rep.add_argument("--out", type=Path, required=True, help="folder for tables and PNGs")
    rep.add_argument("--every", type=float, default=1.0, metavar="S",
                     help="evaluate every S seconds of truth (default 1)")


def _calibration(args: argparse.Namespace) -> Calibration:
    path = args.calibration or args.bag / "calibration"
    if not path.exists():
        raise I24Error(f"{path}: no calibration (give --calibration)")
    return Calibration.load(path)


def cmd_reestimate(args: argparse.Namespace) -> int:
    if args.out.exists():
        raise BagError(args.out, "exists already; not overwriting")
    cal = _calibration(args)
    series, per_side = reestimate(args.bag, cal, [args.method], progress=not args.quiet,
                                  sides=args.side)
    n = write_series(args.out, series[args.method])
    stats: dict[str, dict[str, Any]] = {name: {"backgrounds": e.tried, "instants": len(e.instants),
                    "sift_matches": len(e.sift), "rejected": dict(e.rejected)}
             for name, e in per_side.items()}
    if args.stats:
        args.stats.write_text(json.dumps(stats, indent=1))
    tried = sum(s["backgrounds"] for s in stats.values())
    ok = sum(s["instants"] for s in stats.values())
    print(f"i24-calib: {args.method}: {n} records for {len(stats)} camera-sides from {ok} of "
          f"{tried} instants ({tried - ok} discarded) -> {args.out}")
    return 0


def cmd_drift_report(args: argparse.Namespace) -> int:
    cal = _calibration(args)
    truth = TrueCameras.load(args.bag)
    series: dict[str, list[HomographyRecord]] = {"reference": []}
    for item in args.series:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise I24Error(f"--series {item!r}: expected NAME=BAG")
        series[name] = read_series(path)
    curves = drift_curves(series, cal, truth, every_s=args.every)
    summary = write_report(curves, args.out)
    print((args.out / "summary.md").read_text(), end="")
    print(f"i24-calib: drift report of {len(summary)} series -> {args.out}")
    return 0

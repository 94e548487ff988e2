"""``i24-calib``: fit, convert and report on camera calibrations.

    i24-calib fit CALIB --out DIR [--ransac FT]       re-fit H and P per camera-side
    i24-calib report CALIB [--csv F] [--plot F.png]   fit quality per camera-side
    i24-calib convert CALIB IN.csv OUT.csv --from S --to S [--side NAME] [--boxes]
    i24-calib reestimate BAG --method reference|sift|static|dynamic|online --out SERIES
    i24-calib drift-report BAG --series NAME=SERIES ... --out DIR

Systems for ``convert``: ``image`` (px; needs --side), ``state`` (EPSG:2274 ft),
``roadway`` (ft), ``lonlat`` (WGS84 degrees).  Point CSVs have columns ``x,y`` (``z`` too for
state -> image); box CSVs (``--boxes``, image <-> roadway only) have 16 corner columns
``fbr_x,fbr_y,...,btl_y`` (and optionally ``class``: a box whose fitted height is <= 0 then
takes its class height) or ``x,y,length,width,height,direction``.  Every output row
carries a ``reason`` column (0 = converted; see i24_calib.validity.Invalid).  A row with
more or fewer fields than the header is an error naming the file and line.

``report`` and ``fit`` list a side whose mean state plane error exceeds
GROSS_FIT_ERROR_FT (5 ft) as invalid; ``report`` also lists the median's ill-conditioned
x ranges.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from i24_calib import fit_quality
from i24_calib.calibration import Calibration
from i24_calib.csv_convert import CORNER_COLUMNS, SYSTEMS, convert_boxes, convert_points
from i24_calib.reestimate import commands as reestimate_commands
from i24_calib.refit import refit_calibration
from i24_msgs_py.cli import run_cli

__all__ = ["CORNER_COLUMNS", "main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="i24-calib", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n\n", 1)[1])
    sub = p.add_subparsers(dest="command", required=True)
    fit = sub.add_parser("fit", help="re-fit H and P of every camera-side")
    fit.add_argument("calibration", type=Path)
    fit.add_argument("--out", type=Path, required=True, help="folder for the new calibration")
    fit.add_argument("--ransac", type=float, default=0.0, metavar="FT",
                     help="RANSAC outlier threshold in ft (0 = least squares over all)")
    rep = sub.add_parser("report", help="fit quality per camera-side")
    rep.add_argument("calibration", type=Path)
    rep.add_argument("--csv", type=Path, help="write the per-side table as CSV")
    rep.add_argument("--plot", type=Path, help="write a PNG of the per-side errors")
    conv = sub.add_parser("convert", help="convert a CSV of points or boxes")
    conv.add_argument("calibration", type=Path)
    conv.add_argument("input", type=Path)
    conv.add_argument("output", type=Path)
    conv.add_argument("--from", dest="src", choices=SYSTEMS, required=True)
    conv.add_argument("--to", dest="dst", choices=SYSTEMS, required=True)
    conv.add_argument("--side", help="camera-side, e.g. P10C01_EB (for image)")
    conv.add_argument("--boxes", action="store_true", help="rows are boxes, not points")
    reestimate_commands.add_parsers(sub)
    return p


def _cmd_fit(args: argparse.Namespace) -> int:
    cal = Calibration.load(args.calibration)
    new, fits = refit_calibration(cal, args.ransac, progress=True)
    new.save(args.out)
    print("\n".join(fit_quality.fit_lines(fits, args.out)))
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    cal = Calibration.load(args.calibration)
    rows = fit_quality.side_rows(cal)
    print("\n".join(fit_quality.table_lines(rows) + fit_quality.conditioning_lines(cal)))
    if args.csv:
        fit_quality.write_rows_csv(rows, args.csv)
    if args.plot:
        fit_quality.plot_rows(rows, args.plot)
    return 0


def _cmd_convert(args: argparse.Namespace) -> int:
    cal = Calibration.load(args.calibration)
    convert = convert_boxes if args.boxes else convert_points
    print("\n".join(convert(cal, args.src, args.dst, args.input, args.output, args.side)))
    return 0


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    return {"fit": _cmd_fit, "report": _cmd_report, "convert": _cmd_convert,
            "reestimate": reestimate_commands.cmd_reestimate,
            "drift-report": reestimate_commands.cmd_drift_report}[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-calib``."""
    return run_cli("i24-calib", _main, argv)


if __name__ == "__main__":
    sys.exit(main())

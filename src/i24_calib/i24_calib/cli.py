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
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration, parse_side_name
from i24_calib.geodesy import lonlat_to_state, state_to_lonlat
from i24_calib.homography import apply_homography, in_front, project_to_image
from i24_calib.reestimate import commands as reestimate_commands
from i24_calib.refit import GROSS_FIT_ERROR_FT, gross_fit, refit_calibration
from i24_calib.validity import Invalid, describe
from i24_msgs_py.arrays import CORNER_NAMES
from i24_msgs_py.classes import NUM_CLASSES
from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error

__all__ = ["main"]

SYSTEMS = ("image", "state", "roadway", "lonlat")
CORNER_COLUMNS = [f"{c}_{a}" for c in CORNER_NAMES for a in ("x", "y")]
ROADWAY_COLUMNS = ["x", "y", "length", "width", "height", "direction"]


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


# -- fit / report ---------------------------------------------------------------------------
STATUS_OK, STATUS_UNDEFINED, STATUS_GROSS = "ok", "no homography", "gross fit error"


def _side_rows(cal: Calibration) -> list[dict[str, object]]:
    rows = []
    for name in sorted(cal.sides):
        side = cal.sides[name]
        row: dict[str, object] = {"side": name, "valid": side.valid,
                                  "status": STATUS_OK if side.valid else STATUS_UNDEFINED,
                                  "points": 0, "mean_ft": np.nan, "max_ft": np.nan,
                                  "mean_px": np.nan}
        if side.image_pts is not None and side.state_pts is not None and side.valid:
            err_ft = np.linalg.norm(apply_homography(side.h, side.image_pts)[0]
                                    - side.state_pts, axis=1)
            ground = np.column_stack([side.state_pts, np.zeros(len(side.state_pts))])
            err_px = np.linalg.norm(project_to_image(side.p, ground) - side.image_pts, axis=1)
            row |= {"points": len(err_ft), "mean_ft": err_ft.mean(), "max_ft": err_ft.max(),
                    "mean_px": err_px.mean()}
            if gross_fit(float(err_ft.mean())):
                row |= {"valid": False, "status": STATUS_GROSS}
        rows.append(row)
    return rows


def _names(rows: list[dict[str, object]], status: str) -> list[str]:
    return [str(r["side"]) for r in rows if r["status"] == status]


def _print_table(rows: list[dict[str, object]]) -> None:
    print(f"{'side':<12} {'valid':>5} {'points':>6} {'mean ft':>8} {'max ft':>8} {'mean px':>8}"
          "  status")
    for r in rows:
        print(f"{r['side']:<12} {('yes' if r['valid'] else 'NO'):>5} {r['points']:>6} "
              f"{r['mean_ft']:>8.3f} {r['max_ft']:>8.3f} {r['mean_px']:>8.2f}  {r['status']}")
    scored = [r for r in rows if r["points"]]
    if scored:
        mean_ft = np.mean([float(r["mean_ft"]) for r in scored])  # type: ignore[arg-type]
        print(f"{len(rows)} camera-sides; mean state plane error over sides with points: "
              f"{mean_ft:.4f} ft")
    undefined, gross = _names(rows, STATUS_UNDEFINED), _names(rows, STATUS_GROSS)
    print(f"sides without a valid homography ({len(undefined) + len(gross)}): "
          f"{', '.join(undefined + gross) or 'none'}")
    print(f"  of which invalid for a gross fit error (mean > {GROSS_FIT_ERROR_FT:g} ft) "
          f"({len(gross)}): {', '.join(gross) or 'none'}")


def _print_conditioning(cal: Calibration) -> None:
    lines = cal.roadway.curve.conditioning.report()
    print(f"median spline: {len(lines)} ill-conditioned x range(s)"
          + "".join(f"\n  {line}" for line in lines))


def _write_csv(rows: list[dict[str, object]], path: Path) -> None:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _plot(rows: list[dict[str, object]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scored = [r for r in rows if r["points"]]
    fig, ax = plt.subplots(figsize=(14, 4))
    ax.bar(range(len(scored)), [float(r["mean_ft"]) for r in scored], width=1.0)  # type: ignore[arg-type]
    ax.set_xlabel("camera-side (sorted by name)")
    ax.set_ylabel("mean state plane error (ft)")
    ax.set_title("Homography reprojection error per camera-side")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _cmd_fit(args: argparse.Namespace) -> int:
    cal = Calibration.load(args.calibration)
    new, fits = refit_calibration(cal, args.ransac, progress=True)
    new.save(args.out)
    print(f"{'side':<12} {'points':>6} {'new ft':>8} {'stored ft':>9} {'max ft':>8} {'px':>7}")
    for f in fits:
        print(f"{f.side.name:<12} {f.n_points:>6} {f.mean_ft:>8.4f} {f.stored_mean_ft:>9.4f} "
              f"{f.max_ft:>8.3f} {f.mean_px:>7.2f}{'  INVALID: gross fit error' * f.gross}")
    gross = [f.side.name for f in fits if f.gross]
    print(f"invalid for a gross fit error (mean > {GROSS_FIT_ERROR_FT:g} ft; written undefined) "
          f"({len(gross)}): {', '.join(gross) or 'none'}")
    print(f"mean over {len(fits)} sides: new {np.mean([f.mean_ft for f in fits]):.4f} ft, "
          f"stored {np.nanmean([f.stored_mean_ft for f in fits]):.4f} ft; wrote {args.out}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    cal = Calibration.load(args.calibration)
    rows = _side_rows(cal)
    _print_table(rows)
    _print_conditioning(cal)
    if args.csv:
        _write_csv(rows, args.csv)
    if args.plot:
        _plot(rows, args.plot)
    return 0


# -- convert --------------------------------------------------------------------------------
def _number(text: str, path: Path, line: int, column: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise I24Error(f"{path} line {line}: column {column}: not a number ({text!r})") from None


def _read_csv(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and (line number, fields) rows; blank lines skipped, a row with more or fewer
    fields than the header is an error naming the file and line."""
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = [h.strip() for h in next(reader, [])]
            rows = []
            for row in reader:
                if not any(v.strip() for v in row):
                    continue
                if len(row) != len(header):
                    raise I24Error(f"{path} line {reader.line_num}: {len(row)} field(s), the "
                                   f"header has {len(header)}")
                rows.append((reader.line_num, row))
    except FileNotFoundError:
        raise I24Error(f"{path}: no such file") from None
    return header, rows


def _read_columns(path: Path, columns: list[str], optional: Sequence[str] = ()) -> np.ndarray:
    """(N, len(columns) + len(optional)) floats of a CSV with a header (a missing optional
    column is NaN)."""
    header, rows = _read_csv(path)
    missing = [c for c in columns if c not in header]
    if missing:
        raise I24Error(f"{path}: missing column(s) {', '.join(missing)}")
    out = np.full((len(rows), len(columns) + len(optional)), np.nan)
    for j, name in enumerate([*columns, *optional]):
        if name in header:
            k = header.index(name)
            out[:, j] = [_number(row[k], path, line, name) for line, row in rows]
    return out


def _write_rows(path: Path, columns: list[str], values: np.ndarray, reason: np.ndarray) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*columns, "reason"])
        for row, r in zip(values.tolist(), reason.tolist(), strict=True):
            writer.writerow([*row, r])


def _side_of(cal: Calibration, name: str | None) -> tuple[str, int]:
    if not name:
        raise I24Error("--side NAME (e.g. P10C01_EB) is needed for image coordinates")
    return parse_side_name(name, "--side")


def _points_to_state(cal: Calibration, src: str, pts: np.ndarray,
                     side: str | None) -> tuple[np.ndarray, np.ndarray]:
    if src == "state":
        return pts[:, :2], np.zeros(len(pts), np.uint8)
    if src == "lonlat":
        return lonlat_to_state(pts[:, :2]), np.zeros(len(pts), np.uint8)
    if src == "roadway":
        return cal.roadway.roadway_to_state(pts[:, 0], pts[:, 1])
    s = cal.side(*_side_of(cal, side))
    if not s.valid:
        return np.full((len(pts), 2), np.nan), np.full(len(pts), Invalid.NO_HOMOGRAPHY, np.uint8)
    out, _ = apply_homography(s.h, pts[:, :2])
    front = in_front(s.p, np.column_stack([out, np.zeros(len(out))]))
    return out, np.where(front, 0, Invalid.ABOVE_HORIZON).astype(np.uint8)


def _state_to_points(cal: Calibration, dst: str, xy: np.ndarray, z: np.ndarray,
                     side: str | None) -> tuple[np.ndarray, np.ndarray]:
    zeros = np.zeros(len(xy), np.uint8)
    if dst == "state":
        return xy, zeros
    if dst == "lonlat":
        return state_to_lonlat(xy), zeros
    if dst == "roadway":
        rp = cal.roadway.state_to_roadway(xy)
        return np.column_stack([rp.x, rp.y]), rp.reason
    s = cal.side(*_side_of(cal, side))
    return project_to_image(s.p, np.column_stack([xy, z])), zeros


def _cmd_convert(args: argparse.Namespace) -> int:
    cal = Calibration.load(args.calibration)
    if "image" in (args.src, args.dst):
        _side_of(cal, args.side)
    if args.boxes:
        return _convert_boxes(cal, args)
    has_z = args.src == "state" and args.dst == "image"
    pts = _read_columns(args.input, ["x", "y", "z"] if has_z else ["x", "y"])
    xy, r1 = _points_to_state(cal, args.src, pts, args.side)
    z = pts[:, 2] if has_z else np.zeros(len(pts))
    out, r2 = _state_to_points(cal, args.dst, xy, z, args.side)
    reason = np.where(r1 != 0, r1, r2)
    _write_rows(args.output, ["x", "y"], out, reason)
    print(f"converted {len(pts)} points {args.src} -> {args.dst}: {describe(reason)}")
    return 0


def _convert_boxes(cal: Calibration, args: argparse.Namespace) -> int:
    camera, direction = _side_of(cal, args.side)
    if (args.src, args.dst) == ("image", "roadway"):
        table = _read_columns(args.input, CORNER_COLUMNS, optional=["class"])
        corners = table[:, :16].reshape(-1, 8, 2)
        classes = None if np.isnan(table[:, 16]).all() else _class_ids(table[:, 16], args.input)
        rb = cal.image_to_roadway(camera, direction, corners, classes)
        values = np.column_stack([rb.x, rb.y, rb.length, rb.width, rb.height, rb.direction])
        _write_rows(args.output, ROADWAY_COLUMNS, values, rb.reason)
        reason = rb.reason
        print(f"height from the class (fitted height <= 0): {int(rb.height_from_class.sum())}")
    elif (args.src, args.dst) == ("roadway", "image"):
        b = _read_columns(args.input, ROADWAY_COLUMNS)
        corners, reason = cal.roadway_to_image(camera, direction, *b.T)
        _write_rows(args.output, CORNER_COLUMNS, corners.reshape(-1, 16), reason)
    else:
        raise I24Error("--boxes converts image <-> roadway only")
    print(f"converted {len(reason)} boxes {args.src} -> {args.dst}: {describe(reason)}")
    return 0


def _class_ids(values: np.ndarray, path: Path) -> np.ndarray:
    """The ``class`` column as vehicle class ids (every row needs one, 0..7)."""
    ok = np.isfinite(values) & (values == np.round(values)) & (values >= 0)
    ok &= values < NUM_CLASSES
    if not ok.all():
        raise I24Error(f"{path}: column class: data row {int(np.argmin(ok)) + 1} has "
                       f"{values[np.argmin(ok)]!r}, not a class id 0..{NUM_CLASSES - 1}")
    return values.astype(np.int64)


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

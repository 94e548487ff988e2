"""Fit quality per camera-side (``i24-calib report`` / ``fit``): rows, table lines, CSV, plot.

ROS-free; the command line only prints what these functions return.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration
from i24_calib.homography import apply_homography, project_to_image
from i24_calib.refit import GROSS_FIT_ERROR_FT, SideFit, gross_fit

__all__ = ["STATUS_GROSS", "STATUS_OK", "STATUS_UNDEFINED", "conditioning_lines", "fit_lines",
           "plot_rows", "side_rows", "table_lines", "write_rows_csv"]

STATUS_OK, STATUS_UNDEFINED, STATUS_GROSS = "ok", "no homography", "gross fit error"
Row = dict[str, object]


def side_rows(cal: Calibration) -> list[Row]:
    """One row per camera-side (sorted by name): ``side, valid, status, points, mean_ft,
    max_ft, mean_px``; a side whose mean state plane error is gross is invalid."""
    rows = []
    for name in sorted(cal.sides):
        side = cal.sides[name]
        row: Row = {"side": name, "valid": side.valid,
                    "status": STATUS_OK if side.valid else STATUS_UNDEFINED,
                    "points": 0, "mean_ft": np.nan, "max_ft": np.nan, "mean_px": np.nan}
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


def _names(rows: Sequence[Row], status: str) -> list[str]:
    return [str(r["side"]) for r in rows if r["status"] == status]


def table_lines(rows: Sequence[Row]) -> list[str]:
    """The report table, its mean and the invalid sides, as printed by ``report``."""
    lines = [f"{'side':<12} {'valid':>5} {'points':>6} {'mean ft':>8} {'max ft':>8} "
             f"{'mean px':>8}  status"]
    for r in rows:
        lines.append(f"{r['side']:<12} {('yes' if r['valid'] else 'NO'):>5} {r['points']:>6} "
                     f"{r['mean_ft']:>8.3f} {r['max_ft']:>8.3f} {r['mean_px']:>8.2f}  "
                     f"{r['status']}")
    scored = [r for r in rows if r["points"]]
    if scored:
        mean_ft = np.mean([float(r["mean_ft"]) for r in scored])  # type: ignore[arg-type]
        lines.append(f"{len(rows)} camera-sides; mean state plane error over sides with "
                     f"points: {mean_ft:.4f} ft")
    undefined, gross = _names(rows, STATUS_UNDEFINED), _names(rows, STATUS_GROSS)
    lines.append(f"sides without a valid homography ({len(undefined) + len(gross)}): "
                 f"{', '.join(undefined + gross) or 'none'}")
    lines.append(f"  of which invalid for a gross fit error (mean > {GROSS_FIT_ERROR_FT:g} ft) "
                 f"({len(gross)}): {', '.join(gross) or 'none'}")
    return lines


def conditioning_lines(cal: Calibration) -> list[str]:
    """The median's ill-conditioned x ranges: a count line, then one line per range."""
    ranges = cal.roadway.curve.conditioning.report()
    return [f"median spline: {len(ranges)} ill-conditioned x range(s)",
            *(f"  {line}" for line in ranges)]


def fit_lines(fits: Sequence[SideFit], out: Path) -> list[str]:
    """The table ``fit`` prints: per side new and stored errors, gross sides, the means."""
    lines = [f"{'side':<12} {'points':>6} {'new ft':>8} {'stored ft':>9} {'max ft':>8} "
             f"{'px':>7}"]
    for f in fits:
        lines.append(f"{f.side.name:<12} {f.n_points:>6} {f.mean_ft:>8.4f} "
                     f"{f.stored_mean_ft:>9.4f} {f.max_ft:>8.3f} {f.mean_px:>7.2f}"
                     f"{'  INVALID: gross fit error' * f.gross}")
    gross = [f.side.name for f in fits if f.gross]
    lines.append(f"invalid for a gross fit error (mean > {GROSS_FIT_ERROR_FT:g} ft; written "
                 f"undefined) ({len(gross)}): {', '.join(gross) or 'none'}")
    lines.append(f"mean over {len(fits)} sides: new {np.mean([f.mean_ft for f in fits]):.4f} "
                 f"ft, stored {np.nanmean([f.stored_mean_ft for f in fits]):.4f} ft; "
                 f"wrote {out}")
    return lines


def write_rows_csv(rows: Sequence[Row], path: Path) -> None:
    """The rows as a CSV with a header."""
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def plot_rows(rows: Sequence[Row], path: Path) -> None:
    """A PNG bar chart of the mean state plane error of each side with points."""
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

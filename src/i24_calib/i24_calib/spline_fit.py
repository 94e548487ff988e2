"""Fitting the median spline from yellow-line points (seed, App. 1.6).

1. A least-squares cubic spline per yellow line, parameterized by chord length, with knots
   at least ``knot_spacing`` (200 ft) apart.
2. Midpoints between each 1-ft sample of the EB line and its closest point on the WB line.
3. A spline through the midpoints.
4. Arc-length reparameterization: the median is resampled every ``ds`` (0.1 ft) of arc length.
5. The gamma table: distance from the median to each yellow line every 5 ft of x.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import interpolate

from i24_calib.curve import MedianCurve
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid
from i24_calib.yellow import YellowLineOffsets
from i24_msgs_py.errors import CalibrationError

__all__ = ["MedianFit", "fit_line_spline", "fit_median", "yellow_offsets"]

KNOT_SPACING_FT = 200.0
MIDPOINT_STEP_FT = 1.0
ARC_STEP_FT = 0.1
GAMMA_STEP_FT = 5.0


def _order_along(points: np.ndarray) -> np.ndarray:
    """Sort points along their principal direction (a road is locally a line)."""
    centred = points - points.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    return points[np.argsort(centred @ axis)]


def fit_line_spline(points: np.ndarray, knot_spacing: float = KNOT_SPACING_FT,
                    ds: float = 1.0, reference: np.ndarray | None = None) -> MedianCurve:
    """Least-squares cubic spline through ordered yellow-line points (N, 2) ft, knots
    ``>= knot_spacing`` apart (only where data lie), sampled every ``ds`` of its parameter.

    Args:
        reference: optional (2,) point; the curve is oriented to start nearest to it.
    """
    pts = _order_along(np.asarray(points, dtype=np.float64))
    if reference is not None and (np.linalg.norm(pts[-1] - reference)
                                  < np.linalg.norm(pts[0] - reference)):
        pts = pts[::-1]
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    keep = np.concatenate([[True], np.diff(u) > 1e-6])
    pts, u = pts[keep], u[keep]
    n_int = max(int(u[-1] // knot_spacing) - 1, 0)
    interior = np.linspace(0, u[-1], n_int + 2)[1:-1]
    # Keep a knot only if data lie between it and the previous one (Schoenberg-Whitney).
    counts = np.histogram(u, bins=np.concatenate([[0.0], interior, [u[-1]]]))[0]
    interior = interior[counts[:-1] > 0]
    t = np.concatenate([[u[0]] * 4, interior, [u[-1]] * 4])
    spline = interpolate.make_lsq_spline(u, pts, t, k=3)
    s = np.arange(0.0, u[-1], ds)
    return MedianCurve(spline(s), spline.derivative()(s), ds=ds)


def _arc_length_curve(param_pts: np.ndarray, param_der: np.ndarray, dparam: float,
                      ds: float) -> MedianCurve:
    """Resample a curve given at uniform parameter steps so that u is arc length."""
    seg = np.linalg.norm(np.diff(param_pts, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, arc[-1], ds)
    param = np.interp(s, arc, np.arange(len(arc)) * dparam)
    base = MedianCurve(param_pts, param_der, ds=dparam)
    pos, der, _ = base.evaluate(param)
    tangent = der / np.linalg.norm(der, axis=1, keepdims=True)
    return MedianCurve(pos, tangent, ds=ds)


@dataclass(frozen=True)
class MedianFit:
    """The result of :func:`fit_median`.

    Attributes:
        system: roadway system on the fitted median (with the gamma table).
        eb_line, wb_line: the yellow-line curves.
        midpoints: (M, 2) state plane midpoints the median was fitted to.
    """

    system: RoadwaySystem
    eb_line: MedianCurve
    wb_line: MedianCurve
    midpoints: np.ndarray


def yellow_offsets(median: MedianCurve, eb_line: MedianCurve, wb_line: MedianCurve,
                   step: float = GAMMA_STEP_FT) -> YellowLineOffsets:
    """The gamma table: distance from F(x) to each yellow line, every ``step`` ft of x.

    Where a line has no closest point (beyond its ends) the nearest valid value holds.
    """
    x = np.arange(median.u_min, median.u_max + 1e-9, step)
    pos = median.position(x)
    gammas = []
    for line in (eb_line, wb_line):
        cp = line.closest(pos)
        ok = cp.reason == Invalid.OK
        if not ok.any():
            raise CalibrationError("yellow_offsets: a yellow line lies nowhere beside the median")
        gammas.append(np.interp(x, x[ok], np.abs(cp.cross[ok])))
    return YellowLineOffsets(x0=float(x[0]), step=step, gamma_eb=gammas[0], gamma_wb=gammas[1])


def fit_median(eb_points: np.ndarray, wb_points: np.ndarray, *,
               knot_spacing: float = KNOT_SPACING_FT, ds: float = ARC_STEP_FT,
               reference: np.ndarray | None = None) -> MedianFit:
    """Fit the median and the roadway system from the two interior yellow lines (App. 1.6).

    Args:
        eb_points, wb_points: (N, 2) state plane ft of each yellow line.
        reference: optional (2,) point near where roadway x should start.
    """
    wb = np.asarray(wb_points, dtype=np.float64)
    ref = reference if reference is not None else _order_along(wb)[0]
    eb_line = fit_line_spline(eb_points, knot_spacing, 1.0, ref)
    wb_line = fit_line_spline(wb_points, knot_spacing, 1.0, ref)
    eb_samples = eb_line.position(np.arange(eb_line.u_min, eb_line.u_max, MIDPOINT_STEP_FT))
    cp = wb_line.closest(eb_samples)
    ok = cp.reason == Invalid.OK
    if ok.sum() < 8:
        raise CalibrationError("fit_median: the yellow lines do not overlap")
    wb_pts = wb_line.position(cp.u[ok])
    mid = 0.5 * (eb_samples[ok] + wb_pts)
    mid_curve = fit_line_spline(mid, knot_spacing / 2, 1.0, ref)
    median = _arc_length_curve(mid_curve.points, mid_curve.tangents, mid_curve.ds, ds)
    side = np.sign(np.median(median.closest(eb_line.points[::10]).cross))
    offsets = yellow_offsets(median, eb_line, wb_line)
    system = RoadwaySystem(curve=median, eb_side=int(side) or 1, yellow=offsets)
    return MedianFit(system=system, eb_line=eb_line, wb_line=wb_line, midpoints=mid)

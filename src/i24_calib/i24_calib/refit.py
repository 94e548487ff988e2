"""Re-fitting a calibration's H and P from its correspondences (``i24-calib fit``).

H comes from the image <-> state plane correspondences (eq. 1-3).  P's columns 0, 1, 3 are
inv(H); its column 2 is the z vanishing point, found from world-vertical image lines, times
the scale fitted to points of known height (eq. 4-6).  Where a calibration has no vertical
lines or heights of its own, both are generated from its stored P (the direction of up in
the image does not change when H is re-fitted).

A side whose fit error is gross (mean state plane error > ``GROSS_FIT_ERROR_FT``: wrong
correspondences, not a camera model's residual) is not a valid homography: the re-fitted
calibration holds it undefined (NaN, so conversions answer NO_HOMOGRAPHY) and reports it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_calib.homography import (
    build_p,
    fit_homography,
    fit_z_scale,
    project_to_image,
    vanishing_point,
)
from i24_msgs_py.errors import CalibrationError

__all__ = ["GROSS_FIT_ERROR_FT", "SideFit", "gross_fit", "rebuild_p", "refit_calibration",
           "refit_side", "vertical_lines_from_p"]

_LINE_HEIGHT_FT = 10.0
#: A mean state plane reprojection error above this (ft) is a gross fit: the side is invalid
#: (the real I-24 sides fit to 0.46 ft on average, the worst to a few ft).
GROSS_FIT_ERROR_FT = 5.0


def gross_fit(mean_ft: float, limit_ft: float = GROSS_FIT_ERROR_FT) -> bool:
    """True where a side's mean fit error (ft) is gross (NaN: no error known, not gross)."""
    return bool(mean_ft > limit_ft)


@dataclass(frozen=True)
class SideFit:
    """One camera-side's re-fit and how it compares with the stored matrices.

    Attributes:
        side: the re-fitted side.  n_points: correspondences used.
        mean_ft, max_ft: state plane reprojection error of the new H (ft).
        stored_mean_ft: the same for the stored H.
        mean_px: image reprojection error of the new inv(H) = P[:, [0, 1, 3]] (px).
        gross: mean_ft > GROSS_FIT_ERROR_FT: ``side`` is then undefined (NaN matrices).
    """

    side: CameraSide
    n_points: int
    mean_ft: float
    max_ft: float
    stored_mean_ft: float
    mean_px: float
    gross: bool = False


def vertical_lines_from_p(p: np.ndarray, ground: np.ndarray,
                          height: float = _LINE_HEIGHT_FT) -> np.ndarray:
    """Image segments (L, 2, 2) of world-vertical lines from ``ground`` (L, 2) up ``height`` ft."""
    g = np.asarray(ground, dtype=np.float64).reshape(-1, 2)
    foot = project_to_image(p, np.column_stack([g, np.zeros(len(g))]))
    top = project_to_image(p, np.column_stack([g, np.full(len(g), height)]))
    return np.stack([foot, top], axis=1)


def rebuild_p(h_inv: np.ndarray, p_ref: np.ndarray, ground: np.ndarray,
              heights: np.ndarray) -> np.ndarray:
    """P from ``h_inv`` and the z vanishing point and scale observed through ``p_ref``."""
    vp = vanishing_point(vertical_lines_from_p(p_ref, ground))
    xyz = np.column_stack([ground, heights])
    scale = fit_z_scale(h_inv, vp, xyz, project_to_image(p_ref, xyz))
    return build_p(h_inv, vp, scale)


def refit_side(side: CameraSide, ransac_ft: float = 0.0) -> SideFit:
    """Re-fit H and P of one side from its correspondences."""
    if side.image_pts is None or side.state_pts is None or len(side.image_pts) < 4:
        raise CalibrationError(f"{side.name}: fewer than 4 correspondences")
    fit = fit_homography(side.image_pts, side.state_pts, ransac_ft=ransac_ft)
    ground = side.state_pts[:: max(1, len(side.state_pts) // 12)]
    heights = np.linspace(3.0, 15.0, len(ground))
    p = rebuild_p(fit.h_inv, side.p, ground, heights) if side.valid else np.full((3, 4), np.nan)
    stored = (np.nan if not side.valid else float(np.linalg.norm(
        _apply(side.h, side.image_pts) - side.state_pts, axis=1).mean()))
    new = CameraSide(side.camera_id, side.direction, fit.h, p, side.extent, side.image_pts,
                     side.state_pts)
    return SideFit(new, len(side.image_pts), float(fit.error_ft[fit.inliers].mean()),
                   float(fit.error_ft.max()), stored, float(fit.error_px.mean()))


def _apply(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    from i24_calib.homography import apply_homography

    return apply_homography(h, pts)[0]


def _invalidate_gross(fit: SideFit, limit_ft: float) -> SideFit:
    """The fit with its side undefined (NaN H and P) if its error is gross."""
    if not gross_fit(fit.mean_ft, limit_ft):
        return fit
    side = replace(fit.side, h=np.full((3, 3), np.nan), p=np.full((3, 4), np.nan))
    return replace(fit, side=side, gross=True)


def refit_calibration(cal: Calibration, ransac_ft: float = 0.0, progress: bool = False,
                      gross_ft: float = GROSS_FIT_ERROR_FT) -> tuple[Calibration, list[SideFit]]:
    """Re-fit every side that has correspondences; others are kept as they are.  A side
    whose fit is gross (mean error > ``gross_ft``) is kept undefined and marked ``gross``."""
    from tqdm import tqdm

    fits, sides = [], dict(cal.sides)
    for name in tqdm(sorted(cal.sides), desc="fitting", disable=not progress, unit="side"):
        side = cal.sides[name]
        if side.image_pts is not None and len(side.image_pts) >= 4:
            fit = _invalidate_gross(refit_side(side, ransac_ft), gross_ft)
            fits.append(fit)
            sides[name] = fit.side
    return Calibration(cal.roadway, sides, cal.class_sizes, cal.image_scale), fits

"""Image <-> state plane projections of one camera-side (seed, App. 1, eq. 1-6).

* H (3, 3): image pixels (x = column, y = row) -> state plane ft on the road plane z = 0.
* P (3, 4): state plane (x, y, z, 1) ft -> image pixels (homogeneous).  Its columns 0, 1, 3
  are H^-1 (the plane z = 0) and column 2 is the z vanishing point times a fitted scale.

Fitting H minimizes the state plane reprojection error (eq. 3): ``cv2.findHomography``
(least squares over all points, or RANSAC) gives the start, a Levenberg-Marquardt refinement
in the state plane (coordinates normalized) the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares

from i24_msgs_py.errors import CalibrationError

__all__ = [
    "HomographyFit",
    "apply_homography",
    "build_p",
    "fit_homography",
    "fit_z_scale",
    "in_front",
    "project_to_image",
    "vanishing_point",
]


def apply_homography(h: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map (..., 2) points through a 3x3 homography.

    Returns:
        (mapped (..., 2), w (...)): w is the homogeneous scale (its sign depends on how h is
        scaled; use :func:`in_front` to tell pixels above the horizon).
    """
    p = np.asarray(points, dtype=np.float64)
    w = h[2, 0] * p[..., 0] + h[2, 1] * p[..., 1] + h[2, 2]
    x = (h[0, 0] * p[..., 0] + h[0, 1] * p[..., 1] + h[0, 2]) / w
    y = (h[1, 0] * p[..., 0] + h[1, 1] * p[..., 1] + h[1, 2]) / w
    return np.stack([x, y], axis=-1), w


def project_to_image(p: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """State plane (..., 3) ft -> image (..., 2) px through the 3x4 P."""
    q = np.asarray(xyz, dtype=np.float64)
    rows = [p[r, 0] * q[..., 0] + p[r, 1] * q[..., 1] + p[r, 2] * q[..., 2] + p[r, 3]
            for r in range(3)]
    return np.stack([rows[0] / rows[2], rows[1] / rows[2]], axis=-1)


def in_front(p: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """True where world points (..., 3) lie in front of the camera of P (positive depth).

    The sign of depth is sign(det(P[:, :3])) * (P X)_3 (Hartley & Zisserman, eq. 6.15), so it
    does not depend on how P or H happen to be scaled.  A pixel above the horizon maps through
    H to a road point behind the camera.
    """
    q = np.asarray(xyz, dtype=np.float64)
    w = p[2, 0] * q[..., 0] + p[2, 1] * q[..., 1] + p[2, 2] * q[..., 2] + p[2, 3]
    return np.sign(np.linalg.det(p[:, :3])) * w > 0


def _normalizer(points: np.ndarray) -> np.ndarray:
    """Similarity T with T @ points centred at 0 and of mean distance sqrt(2) (Hartley)."""
    mean = points.mean(axis=0)
    scale = np.sqrt(2) / max(np.linalg.norm(points - mean, axis=1).mean(), 1e-12)
    return np.array([[scale, 0, -scale * mean[0]], [0, scale, -scale * mean[1]], [0, 0, 1]])


@dataclass(frozen=True)
class HomographyFit:
    """A fitted H with its errors.

    Attributes:
        h: (3, 3) image -> state plane, h[2, 2] = 1.
        h_inv: (3, 3) inv(h) normalized to h_inv[2, 2] = 1 (consistent with h).
        error_ft: (N,) state plane reprojection error per correspondence (ft).
        error_px: (N,) image reprojection error of inv(h) per correspondence (px).
        inliers: (N,) bool, the points used (all unless RANSAC).
    """

    h: np.ndarray
    h_inv: np.ndarray
    error_ft: np.ndarray
    error_px: np.ndarray
    inliers: np.ndarray


def fit_homography(image_pts: np.ndarray, state_pts: np.ndarray, *, ransac_ft: float = 0.0,
                   refine: bool = True) -> HomographyFit:
    """Fit H from N >= 4 correspondences (image px (N, 2), state plane ft (N, 2)).

    Args:
        ransac_ft: if > 0, RANSAC with this state plane outlier threshold (ft) first.
        refine: minimize eq. 3 (sum of squared state plane errors) over the inliers.
    """
    img = np.asarray(image_pts, dtype=np.float64).reshape(-1, 2)
    sp = np.asarray(state_pts, dtype=np.float64).reshape(-1, 2)
    if len(img) < 4 or len(img) != len(sp):
        raise CalibrationError(f"fit_homography needs N >= 4 matching points, got {len(img)} image "
                               f"and {len(sp)} state plane points")
    t_img, t_sp = _normalizer(img), _normalizer(sp)
    img_n, _ = apply_homography(t_img, img)
    sp_n, _ = apply_homography(t_sp, sp)
    method = cv2.RANSAC if ransac_ft > 0 else 0
    threshold = ransac_ft * t_sp[0, 0] if ransac_ft > 0 else 3.0
    hn, mask = cv2.findHomography(img_n, sp_n, method, threshold)
    if hn is None:
        raise CalibrationError("fit_homography: the points are degenerate (collinear or repeated)")
    inliers = mask.ravel().astype(bool) if mask is not None else np.ones(len(img), bool)
    if refine:
        def residuals(params: np.ndarray) -> np.ndarray:
            mapped, _ = apply_homography(np.append(params, 1.0).reshape(3, 3), img_n[inliers])
            return (mapped - sp_n[inliers]).ravel()

        hn = np.append(least_squares(residuals, (hn / hn[2, 2]).ravel()[:8], method="lm",
                                     xtol=1e-15, ftol=1e-15).x, 1.0).reshape(3, 3)
    h = np.linalg.inv(t_sp) @ hn @ t_img
    h = h / h[2, 2]
    h_inv = np.linalg.inv(h)
    h_inv = h_inv / h_inv[2, 2]
    mapped, _ = apply_homography(h, img)
    back, _ = apply_homography(h_inv, sp)
    return HomographyFit(h=h, h_inv=h_inv, error_ft=np.linalg.norm(mapped - sp, axis=1),
                         error_px=np.linalg.norm(back - img, axis=1), inliers=inliers)


def vanishing_point(segments: np.ndarray) -> np.ndarray:
    """Least-squares intersection of image lines (the z vanishing point, eq. 5).

    Args:
        segments: (L >= 2, 2, 2) image px, two points on each line (world-vertical lines).
    Returns:
        (3,) homogeneous vanishing point, unit norm, sign such that the last entry >= 0.
    """
    seg = np.asarray(segments, dtype=np.float64)
    if seg.ndim != 3 or seg.shape[1:] != (2, 2) or seg.shape[0] < 2:
        raise ValueError(f"vanishing_point needs (L >= 2, 2, 2) segments, got {seg.shape}")
    t = _normalizer(seg.reshape(-1, 2))
    ends = apply_homography(t, seg)[0]
    a = np.concatenate([ends[:, 0], np.ones((len(seg), 1))], axis=1)
    b = np.concatenate([ends[:, 1], np.ones((len(seg), 1))], axis=1)
    lines = np.cross(a, b)
    lines /= np.linalg.norm(lines[:, :2], axis=1, keepdims=True)
    vp = np.linalg.inv(t) @ np.linalg.svd(lines)[2][-1]
    vp /= np.linalg.norm(vp)
    return vp if vp[2] >= 0 else -vp


def fit_z_scale(h_inv: np.ndarray, vp: np.ndarray, xyz: np.ndarray,
                image_pts: np.ndarray) -> float:
    """The scale s of P's column 2 = s * vp minimizing the reprojection error (eq. 6) of
    points with known height: state plane (N, 3) ft and their image positions (N, 2) px."""
    q = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    obs = np.asarray(image_pts, dtype=np.float64).reshape(-1, 2)
    ground = h_inv @ np.stack([q[:, 0], q[:, 1], np.ones(len(q))])      # (3, N)
    z = q[:, 2]
    if not np.any(np.abs(z) > 0):
        raise ValueError("fit_z_scale needs points with non-zero height")
    # Algebraic start: (ground_xy + s z vp_xy) - obs (ground_w + s z vp_w) = 0, linear in s.
    e = ground[:2] - obs.T * ground[2]
    f = z * (vp[:2, None] - obs.T * vp[2])
    s0 = -float((e * f).sum() / (f * f).sum())

    def residuals(s: np.ndarray) -> np.ndarray:
        proj = ground + s[0] * z * vp[:, None]
        return (proj[:2] / proj[2] - obs.T).ravel()

    return float(least_squares(residuals, [s0], method="lm", xtol=1e-15, ftol=1e-15).x[0])


def build_p(h_inv: np.ndarray, vp: np.ndarray, scale: float) -> np.ndarray:
    """P (3, 4) = [h_inv[:, 0], h_inv[:, 1], scale * vp, h_inv[:, 2]] (eq. 4)."""
    return np.column_stack([h_inv[:, 0], h_inv[:, 1], scale * np.asarray(vp), h_inv[:, 2]])

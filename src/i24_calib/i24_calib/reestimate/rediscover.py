"""One instant's homography from rediscovered lane markings (seed App. 2.2, steps 4-11).

The labels are image <-> state plane points on lane-dash corners in the reference frame (the
simulator's annotator clicks, or a real calibration's correspondences).  At time t:

4. the SIFT-FLANN homography ``G`` (reference -> t) moves every labeled image point: a seed;
5. the background is binarized (local contrast) and its contours found;
6. each contour's largest-area 4-corner quadrilateral (from its convex hull);
7. contours are filtered on area, contour / quadrilateral area ratio and area against the
   same marking's quadrilateral in the reference frame;
8. each seed takes the nearest quadrilateral corner within ``search_px``;
9. a RANSAC homography maps those corners to the labels' state plane points (~2 ft outlier
   threshold);
10. it is rejected if it moves the labels farther than ``max_drift_ft`` from the reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import cv2
import numpy as np

from i24_calib.homography import apply_homography, fit_homography
from i24_calib.reestimate.image_match import MatchRejected
from i24_msgs_py.errors import I24Error

__all__ = ["InstantEstimate", "Labels", "Quads", "RediscoveryConfig", "find_quads",
           "rediscover", "reference_areas"]

_MAX_HULL = 16


@dataclass(frozen=True)
class RediscoveryConfig:
    """Attributes:
        upsample: image scale factor before binarizing (finer contours, corners to 1/k px).
        block_px: local-mean window (px, odd) of the binarization.  offset: grey levels a
        marking must exceed its surroundings by.  min_area_px, max_area_px: contour area
        (original px).  min_fill: contour / quadrilateral area.  area_ratio: allowed
        quadrilateral area / reference area.  search_px: seed to corner distance.
        ransac_ft: RANSAC threshold (ft).  min_points: fewest corners.  max_drift_ft: the
        largest label displacement from the reference accepted.
    """

    upsample: int = 2
    block_px: int = 31
    offset: float = 25.0
    min_area_px: float = 3.0
    max_area_px: float = 5000.0
    min_fill: float = 0.55
    area_ratio: tuple[float, float] = (0.5, 2.0)
    search_px: float = 4.0
    ransac_ft: float = 2.0
    min_points: int = 12
    max_drift_ft: float = 25.0

    def __post_init__(self) -> None:
        if self.upsample < 1 or self.block_px < 3 or self.block_px % 2 == 0:
            raise I24Error("rediscovery: upsample must be >= 1 and block_px odd and >= 3")
        lo, hi = self.area_ratio
        if not 0 < lo < 1 < hi:
            raise I24Error(f"rediscovery area_ratio: need 0 < lo < 1 < hi, got {self.area_ratio}")
        for name in ("min_fill", "search_px", "ransac_ft", "max_drift_ft"):
            if not getattr(self, name) > 0:
                raise I24Error(f"rediscovery {name}: must be > 0")
        if self.min_points < 4:
            raise I24Error("rediscovery min_points: must be >= 4")


@dataclass(frozen=True, eq=False)
class Labels:
    """A camera-side's labeled points.  image: (N, 2) px in the reference frame.
    state: (N, 2) state plane ft."""

    image: np.ndarray
    state: np.ndarray

    def __post_init__(self) -> None:
        img = np.asarray(self.image, np.float64).reshape(-1, 2)
        st = np.asarray(self.state, np.float64).reshape(-1, 2)
        if len(img) != len(st):
            raise I24Error(f"labels: {len(img)} image points but {len(st)} state plane points")
        object.__setattr__(self, "image", img)
        object.__setattr__(self, "state", st)


@dataclass(frozen=True, eq=False)
class Quads:
    """Marking candidates of one image.  corners: (Q, 4, 2) px.  area: (Q,) px^2."""

    corners: np.ndarray
    area: np.ndarray


@dataclass(frozen=True, eq=False)
class InstantEstimate:
    """One instant's homography.

    Attributes:
        stamp_ns: the background's centre.  h: (3, 3) image px -> state plane ft.
        g: (3, 3) reference px -> current px (SIFT-FLANN).  image_pts, state_pts: (K, 2) the
        inlier correspondences.  rmse_ft: their state plane residual.
    """

    stamp_ns: int
    h: np.ndarray
    g: np.ndarray
    image_pts: np.ndarray
    state_pts: np.ndarray
    rmse_ft: float


def _max_area_quad(hull: np.ndarray) -> tuple[np.ndarray, float]:
    """The largest-area quadrilateral with vertices on a convex polygon (M, 2) (in order)."""
    m = len(hull)
    idx = np.array(list(combinations(range(m), 4)))
    q = hull[idx]  # (C, 4, 2), convex order kept
    x, y = q[..., 0], q[..., 1]
    area = 0.5 * np.abs((x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y).sum(axis=1))
    best = int(np.argmax(area))
    return q[best], float(area[best])


def find_quads(image: np.ndarray, config: RediscoveryConfig) -> Quads:
    """Bright marking blobs of a BGR or grey image as 4-corner quadrilaterals (px)."""
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    k = config.upsample
    if k > 1:
        gray = cv2.resize(gray, None, fx=k, fy=k, interpolation=cv2.INTER_LINEAR)
    local = cv2.blur(gray.astype(np.float32), (config.block_px * k, config.block_px * k))
    binary = ((gray.astype(np.float32) - local) > config.offset).astype(np.uint8)
    contours, _ = cv2.findContours(binary, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    corners, areas = [], []
    lo, hi = config.min_area_px * k * k, config.max_area_px * k * k
    for c in contours:
        hull: np.ndarray = cv2.convexHull(c).reshape(-1, 2).astype(np.float64)
        hull_area = cv2.contourArea(hull.astype(np.float32))
        if not lo <= hull_area <= hi or len(hull) < 4:
            continue
        eps = 0.5
        while len(hull) > _MAX_HULL:
            hull = cv2.approxPolyDP(hull.astype(np.float32), eps, True).reshape(-1, 2)
            eps *= 1.5
        if len(hull) < 4:
            continue
        quad, area = _max_area_quad(hull.astype(np.float64))
        blob = cv2.contourArea(c) + 0.5 * cv2.arcLength(c, True)  # pixel area, boundary in
        if area <= 0 or blob / max(area, 1e-9) < config.min_fill:
            continue
        corners.append((quad + 0.5) / k - 0.5)  # pixel centres back to original px
        areas.append(area / (k * k))
    if not corners:
        return Quads(np.zeros((0, 4, 2)), np.zeros(0))
    return Quads(np.array(corners), np.array(areas))


def _nearest_corners(seeds: np.ndarray, quads: Quads, search_px: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each seed (N, 2): the nearest quad corner, its quad index (-1 if none within
    ``search_px``) and distance.  One corner serves at most one seed (the nearest)."""
    n = len(seeds)
    if len(quads.area) == 0 or n == 0:
        return np.zeros((n, 2)), np.full(n, -1), np.full(n, np.inf)
    flat = quads.corners.reshape(-1, 2)
    d = np.linalg.norm(seeds[:, None, :] - flat[None, :, :], axis=2)
    j = d.argmin(axis=1)
    dist = d[np.arange(n), j]
    quad = np.where(dist <= search_px, j // 4, -1)
    order = np.argsort(dist)  # one corner per seed: the closest seed keeps it
    taken: set[int] = set()
    for i in order:
        if quad[i] >= 0:
            if j[i] in taken:
                quad[i] = -1
            taken.add(int(j[i]))
    return flat[j], quad, dist


def reference_areas(reference: np.ndarray, labels: Labels, config: RediscoveryConfig
                    ) -> np.ndarray:
    """(N,) area of each label's marking quadrilateral in the reference frame (NaN: none)."""
    quads = find_quads(reference, config)
    _, quad, _ = _nearest_corners(labels.image, quads, config.search_px)
    return np.where(quad >= 0, quads.area[np.maximum(quad, 0)] if len(quads.area) else np.nan,
                    np.nan)


def rediscover(background: np.ndarray, stamp_ns: int, g: np.ndarray, labels: Labels,
               ref_area: np.ndarray, h_ref: np.ndarray, config: RediscoveryConfig
               ) -> InstantEstimate:
    """Steps 4-11 for one background; raises :class:`MatchRejected` (the caller counts it)
    when the instant gives no trustworthy homography."""
    seeds, _ = apply_homography(g, labels.image)
    quads = find_quads(background, config)
    corner, quad, _ = _nearest_corners(seeds, quads, config.search_px)
    ok = quad >= 0
    if len(quads.area):
        ratio = quads.area[np.maximum(quad, 0)] / ref_area
        lo, hi = config.area_ratio
        ok &= np.isfinite(ratio) & (ratio >= lo) & (ratio <= hi)
    if ok.sum() < config.min_points:
        raise MatchRejected("few_markings", f"{int(ok.sum())} < {config.min_points}")
    try:
        fit = fit_homography(corner[ok], labels.state[ok], ransac_ft=config.ransac_ft)
    except ValueError as exc:
        raise MatchRejected("degenerate_markings", str(exc)) from None
    inl = fit.inliers
    if inl.sum() < config.min_points:
        raise MatchRejected("few_inliers_ft", f"{int(inl.sum())} < {config.min_points}")
    moved, _ = apply_homography(fit.h, labels.image)
    base, _ = apply_homography(h_ref, labels.image)
    drift = float(np.nanmax(np.linalg.norm(moved - base, axis=1)))
    if not drift <= config.max_drift_ft:
        raise MatchRejected("drift_limit", f"{drift:.1f} ft > {config.max_drift_ft}")
    rmse = float(np.sqrt(np.mean(fit.error_ft[inl] ** 2)))
    return InstantEstimate(stamp_ns, fit.h, g, corner[ok][inl], labels.state[ok][inl], rmse)

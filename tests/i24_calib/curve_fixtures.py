"""Ill-conditioned median curves and a dense brute-force closest point to check against."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from i24_calib.curve import ClosestPoints, MedianCurve

#: Spacing (ft of u) of the dense reference search (between samples even the wiggle's
#: 0.15 ft radius moves the curve < 1e-3 ft off their chord), then two polishing grids.
DENSE_STEP = 0.02
_POLISH = (81, 41)


def perturbed(curve: MedianCurve, x0: float, length: float, *, amp: float = 1.5,
              wavelength: float = 4.0, slide: float = 0.4, finger: float = 30.0) -> MedianCurve:
    """``curve`` with a tight wiggle on u in [x0, x0 + length]: a normal ripple of ``amp`` ft
    and ``wavelength`` ft (radius of curvature well under 1 ft), a tangential slide (dS/du
    from ~0.8 to ~10) and, mid-way, a ``finger``: a 30 ft excursion 6 ft wide, so the curve
    folds back on itself.  Same samples and parameter as ``curve`` elsewhere."""
    u = curve.u0 + curve.ds * np.arange(len(curve.points))
    window = np.sin(np.pi * np.clip((u - x0) / length, 0.0, 1.0)) ** 2
    phase = 2 * np.pi * (u - x0) / wavelength
    _, tangent, normal = curve.frame(u)
    across = amp * window * np.sin(phase) + finger * np.exp(-((u - x0 - length / 2) / 3.0) ** 2)
    along = slide * window * np.sin(phase / 2)
    pts = curve.points + across[:, None] * normal + along[:, None] * tangent
    return MedianCurve(pts, np.gradient(pts, curve.ds, axis=0), ds=curve.ds, u0=curve.u0)


def hairpin(gap: float = 80.0, straight: float = 800.0, ds: float = 1.0) -> MedianCurve:
    """East for ``straight`` ft, a half circle of diameter ``gap``, west again: two parallel
    branches ``gap`` ft apart (arc length parameter)."""
    r = gap / 2
    s = np.arange(0.0, 2 * straight + np.pi * r + ds / 2, ds)
    theta = np.clip((s - straight) / r, 0.0, np.pi)
    back = np.maximum(s - straight - np.pi * r, 0.0)
    x = np.where(s < straight, s, straight + r * np.sin(theta)) - back
    y = np.where(s < straight, 0.0, r - r * np.cos(theta))
    bend = (s >= straight) & (s <= straight + np.pi * r)
    tx = np.where(bend, np.cos(theta), np.where(s < straight, 1.0, -1.0))
    ty = np.where(bend, np.sin(theta), 0.0)
    origin = np.array([1.77e6, 6.2e5])
    return MedianCurve(origin + np.column_stack([x, y]), np.column_stack([tx, ty]), ds=ds)


def around(curve: MedianCurve, x0: float, x1: float, offset: float, n: int,
           seed: int = 0) -> np.ndarray:
    """(n, 2) points within ``offset`` ft across ``curve`` at x uniform in [x0, x1]."""
    rng = np.random.default_rng(seed)
    pos, _, normal = curve.frame(rng.uniform(x0, x1, n))
    return pos + rng.uniform(-offset, offset, n)[:, None] * normal


def dense_closest(curve: MedianCurve, points: np.ndarray, u_lo: float,
                  u_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Brute force: the nearest of samples every DENSE_STEP ft of u on [u_lo, u_hi], polished
    on two finer grids around it.  Returns u (N,) and distance (N,)."""
    u = np.arange(u_lo, u_hi, DENSE_STEP)
    dist, k = cKDTree(curve.position(u)).query(points)
    best, half = u[k], DENSE_STEP
    rows = np.arange(len(points))
    for n in _POLISH:
        fine = np.clip(best[:, None] + np.linspace(-half, half, n), curve.u_min, curve.u_max)
        dist = np.linalg.norm(curve.position(fine.ravel()).reshape(*fine.shape, 2)
                              - points[:, None], axis=2)
        j = dist.argmin(axis=1)
        best, dist, half = fine[rows, j], dist[rows, j], 2 * half / (n - 1)
    return best, dist


def miss_ft(curve: MedianCurve, cp: ClosestPoints, points: np.ndarray, u_lo: float,
            u_hi: float) -> np.ndarray:
    """(N,) ft between each returned foot F(u) and the dense search's foot."""
    u_true, _ = dense_closest(curve, points, u_lo, u_hi)
    return np.linalg.norm(curve.position(cp.u) - curve.position(u_true), axis=1)

"""The median curve F(u) of a roadway: a plane curve in state plane feet, parameterized by
roadway x (ft), sampled every ``ds`` feet and interpolated by cubic Hermite segments.

The closest point on F to a state plane point (seed, App. 1.3, eq. 7-8) is the *global*
minimizer of |F(u) - p|, found in two stages, both vectorized over points:

1. local: a lookup-grid guess G~ (the curve parameter of the nearest sample to the grid
   cell) refined by Newton's method on ``(F(u) - p) . F'(u) = 0`` to better than ``tol``
   ft; the answer is kept where the curve's conditioning certifies it global (the point is
   closer than the certified radius of its foot's segment, :mod:`i24_calib.conditioning`);
2. global: every other point goes through an exhaustive pruned search
   (:mod:`i24_calib.closest_global`), which returns the global closest point or flags a tie.

:meth:`MedianCurve.closest_frames` (:mod:`i24_calib.feet`) is the same search for bulk
conversions, with each foot's frame and arc length from one evaluation.

Roadway x is the curve parameter; where the parameter is not arc length (dS/du != 1),
:meth:`MedianCurve.arc_length_at` gives the arc length S(u) that lengths are measured in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from scipy import interpolate
from scipy.spatial import cKDTree

from i24_calib.closest_global import global_closest
from i24_calib.conditioning import (
    MIN_RADIUS_FT,
    SPEED_TOLERANCE,
    CurveConditioning,
    analyse_curve,
)
from i24_calib.feet import CERT_MARGIN_FT, NEWTON_STEPS, BulkFeet, FootFrames
from i24_calib.validity import Invalid
from i24_msgs_py.errors import CalibrationError

__all__ = ["ClosestPoints", "FootFrames", "MedianCurve"]

_ARC_NEWTON_STEPS = 4


@dataclass(frozen=True)
class ClosestPoints:
    """Closest points on the median for N query points.

    Attributes:
        u: (N,) curve parameter (roadway x, ft) of the closest point.
        cross: (N,) cross(unit tangent, p - F(u)) in ft: the left-positive signed distance.
        radius: (N,) local radius of curvature at u, ft (inf on a straight).
        reason: (N,) uint8 :class:`~i24_calib.validity.Invalid` codes.
        global_search: (N,) bool, points the local stage could not certify.
    """

    u: np.ndarray
    cross: np.ndarray
    radius: np.ndarray
    reason: np.ndarray
    global_search: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class MedianCurve(BulkFeet):
    """Cubic Hermite curve through samples ``points[k] = F(u0 + k * ds)``.

    Attributes:
        points: (K, 2) float64 state plane ft.
        tangents: (K, 2) float64 dF/du at the samples (unit length for arc length u).
        ds: sample spacing in u (ft).
        u0: parameter of the first sample (ft).
        guess_cell: cell size (ft) of the initial-guess lookup grid.
        max_offset: farthest distance from the curve (ft) the guess grid covers.
        min_radius_ft: a bend tighter than this makes its x range ill-conditioned.
        speed_tolerance: |dS/du - 1| beyond this is reported (x is not arc length).
    """

    points: np.ndarray
    tangents: np.ndarray
    ds: float = 1.0
    u0: float = 0.0
    guess_cell: float = 20.0
    max_offset: float = 200.0
    min_radius_ft: float = MIN_RADIUS_FT
    speed_tolerance: float = SPEED_TOLERANCE
    _coef: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pts = np.array(self.points, dtype=np.float64)
        tan = np.array(self.tangents, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2 or tan.shape != pts.shape:
            raise CalibrationError(f"MedianCurve: points and tangents must be (K >= 2, 2), got "
                                   f"{pts.shape} and {tan.shape}")
        if not (np.isfinite(pts).all() and np.isfinite(tan).all()):
            raise CalibrationError("MedianCurve: points and tangents must be finite")
        if not self.ds > 0:
            raise CalibrationError(f"MedianCurve: ds must be > 0, got {self.ds}")
        for arr in (pts, tan):
            arr.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "tangents", tan)
        # Per segment polynomial p(t) = a + b t + c t^2 + d t^3, t in [0, 1].
        p0, p1 = pts[:-1], pts[1:]
        m0, m1 = tan[:-1] * self.ds, tan[1:] * self.ds
        coef = np.stack([p0, m0, 3 * (p1 - p0) - 2 * m0 - m1, 2 * (p0 - p1) + m0 + m1], axis=0)
        # rows: a_x b_x c_x d_x a_y b_y c_y d_y; column k: segment k (gathered at once)
        object.__setattr__(self, "_coef", np.ascontiguousarray(coef.transpose(2, 0, 1)
                                                              .reshape(8, -1)))

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_tck(cls, tck: tuple[Any, Any, int], u_start: float, u_end: float,
                 ds: float = 1.0, **kwargs: Any) -> MedianCurve:
        """Sample a scipy ``splprep`` spline ``(t, [cx, cy], k)`` of u on [u_start, u_end]."""
        n = int(np.floor((u_end - u_start) / ds)) + 1
        u = u_start + ds * np.arange(n)
        pts = np.stack(interpolate.splev(u, tck), axis=1)
        tan = np.stack(interpolate.splev(u, tck, der=1), axis=1)
        return cls(pts, tan, ds=ds, u0=u_start, **kwargs)

    @property
    def u_min(self) -> float:
        return self.u0

    @property
    def u_max(self) -> float:
        return self.u0 + self.ds * (len(self.points) - 1)

    # -- evaluation ---------------------------------------------------------------------
    def _segment(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segment index (clipped to the curve) and local t of u (N,)."""
        s = (u - self.u0) * (1.0 / self.ds)
        finite = np.isfinite(s)                      # NaN u: NaN out
        i = np.floor(s if finite.all() else np.where(finite, s, 0.0)).astype(np.int64)
        np.minimum(np.maximum(i, 0, out=i), len(self.points) - 2, out=i)
        return i, s - i

    def _eval_xy(self, u: np.ndarray, order: int) -> list[np.ndarray]:
        """[x, y, x', y', x'', y''] (up to ``order``) at u (N,), as 1-D arrays."""
        i, t = self._segment(u)
        coef = np.take(self._coef, i, axis=1)   # (8, N): one gather for every coefficient
        out = []
        for axis in (0, 1):
            a, b, c, d = coef[4 * axis:4 * axis + 4]
            out.append(a + t * (b + t * (c + t * d)))
            if order >= 1:
                out.append((b + t * (2 * c + 3 * t * d)) * (1.0 / self.ds))
            if order >= 2:
                out.append((2 * c + 6 * t * d) * (1.0 / self.ds**2))
        per = order + 1
        return [out[k * per + j] for j in range(per) for k in (0, 1)]

    def evaluate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """F(u), F'(u), F''(u) for u of shape (N,): three (N, 2) arrays (ft, -, 1/ft)."""
        x, y, dx, dy, ddx, ddy = self._eval_xy(np.asarray(u, dtype=np.float64).reshape(-1), 2)
        return (np.stack([x, y], -1), np.stack([dx, dy], -1), np.stack([ddx, ddy], -1))

    def position(self, u: np.ndarray) -> np.ndarray:
        """F(u): (N, 2) state plane ft."""
        return self.evaluate(u)[0]

    def frame(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """F(u), unit tangent and unit left normal at u: three (N, 2) arrays."""
        pos, der, _ = self.evaluate(u)
        tangent = der / np.linalg.norm(der, axis=-1, keepdims=True)
        normal = np.stack([-tangent[..., 1], tangent[..., 0]], axis=-1)
        return pos, tangent, normal

    def radius_of_curvature(self, u: np.ndarray) -> np.ndarray:
        """|1 / kappa(u)| in ft (inf where the curve is straight)."""
        _, der, der2 = self.evaluate(u)
        num = np.linalg.norm(der, axis=-1) ** 3
        den = np.abs(der[..., 0] * der2[..., 1] - der[..., 1] * der2[..., 0])
        with np.errstate(divide="ignore"):
            return num / den

    # -- arc length ---------------------------------------------------------------------
    @cached_property
    def conditioning(self) -> CurveConditioning:
        """Segment bounds, certified radii and ill-conditioned ranges (computed once)."""
        return analyse_curve(self._coef, self.ds, self.u0, self.max_offset,
                             self.min_radius_ft, self.speed_tolerance)

    def _partial_arc(self, i: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc length (ft) from the start of segment i to local t (N,), and dS/dt."""
        a0, a1, a2, a3, a4 = self.conditioning.bounds.arc[:, i]
        inner = a0 + t * (a1 + t * (a2 + t * (a3 + t * a4)))
        return t * inner, a0 + t * (2 * a1 + t * (3 * a2 + t * (4 * a3 + t * 5 * a4)))

    def arc_length_at(self, u: np.ndarray) -> np.ndarray:
        """S(u): arc length (ft) from F(u0) to F(u), (N,) for u (N,) (NaN stays NaN)."""
        u = np.asarray(u, dtype=np.float64).reshape(-1)
        i, t = self._segment(u)
        return self.conditioning.bounds.cum[i] + self._partial_arc(i, t)[0]

    def param_at_arc(self, s: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`arc_length_at`: u (N,) with S(u) = s (N,) ft."""
        s = np.asarray(s, dtype=np.float64).reshape(-1)
        bounds = self.conditioning.bounds
        finite = np.isfinite(s)
        i = np.clip(np.searchsorted(bounds.cum, np.where(finite, s, 0.0), side="right") - 1,
                    0, len(bounds.length) - 1)
        t = (s - bounds.cum[i]) / np.maximum(bounds.length[i], 1e-300)
        for _ in range(_ARC_NEWTON_STEPS):
            arc, speed = self._partial_arc(i, t)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = t - (bounds.cum[i] + arc - s) / speed
        return self.u0 + (i + t) * self.ds

    def arc_length(self, u_from: float, u_to: float) -> float:
        """Length of the curve between two parameters (ft; negative if u_to < u_from)."""
        s = self.arc_length_at(np.array([u_from, u_to]))
        return float(s[1] - s[0])

    # -- closest point: local stage -----------------------------------------------------
    @cached_property
    def _grid(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Guess grid: origin (2,), u of the nearest sample per cell (NaN = too far), cell."""
        cell = self.guess_cell
        lo = self.points.min(axis=0) - self.max_offset - cell
        hi = self.points.max(axis=0) + self.max_offset + cell
        shape = np.ceil((hi - lo) / cell).astype(int)
        step = max(1, int(cell / 4 / self.ds))
        samples = self.points[::step]
        u_samples = self.u0 + self.ds * step * np.arange(len(samples))
        xs = lo[0] + cell * (np.arange(shape[0]) + 0.5)
        ys = lo[1] + cell * (np.arange(shape[1]) + 0.5)
        centers = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
        dist, idx = cKDTree(samples).query(centers, distance_upper_bound=self.max_offset + cell)
        guess = np.full(len(centers), np.nan)
        ok = np.isfinite(dist)
        guess[ok] = u_samples[idx[ok]]
        return lo, guess.reshape(shape).astype(np.float64), cell

    @cached_property
    def _sample_tree(self) -> cKDTree:
        return cKDTree(self.points)

    def initial_guess(self, points: np.ndarray) -> np.ndarray:
        """G~: the parameter of the nearest sample to each point's grid cell, NaN if too far."""
        lo, grid, cell = self._grid
        ij = np.floor((points - lo) / cell)
        inside = np.all((ij >= 0) & (ij < grid.shape), axis=-1) & np.isfinite(ij).all(axis=-1)
        ij = np.where(inside[:, None], ij, 0).astype(np.int64)
        return np.where(inside, grid[ij[:, 0], ij[:, 1]], np.nan)

    def _newton(self, p: np.ndarray, active: np.ndarray, u: np.ndarray,
                tol: float, du: np.ndarray | None = None,
                steps: int = NEWTON_STEPS) -> np.ndarray:
        """Newton steps on ``(F(u) - p) . F'(u) = 0`` for the ``active`` rows (u updated in
        place); returns the last step |du| per row (0, or ``du``'s, for inactive rows)."""
        px, py = p[:, 0], p[:, 1]
        du = np.zeros(len(p)) if du is None else du
        for _ in range(steps):
            if active.size == 0:
                break
            ua = u[active]
            x, y, dx, dy, ddx, ddy = self._eval_xy(ua, 2)
            rx, ry = x - px[active], y - py[active]
            f = rx * dx + ry * dy
            fp = dx * dx + dy * dy + rx * ddx + ry * ddy
            new = np.clip(ua - f / np.where(np.abs(fp) > 1e-12, fp, 1e-12),
                          self.u_min, self.u_max)
            du[active] = new - ua
            u[active] = new
            active = active[np.abs(du[active]) >= tol]
        return du

    def _foot(self, p: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At u (N,): cross(unit tangent, p - F(u)) (ft), radius of curvature (ft) and
        |p - F(u)| (ft)."""
        x, y, dx, dy, ddx, ddy = self._eval_xy(u, 2)
        rx, ry = p[:, 0] - x, p[:, 1] - y
        speed = np.hypot(dx, dy)
        with np.errstate(divide="ignore", invalid="ignore"):
            radius = speed**3 / np.abs(dx * ddy - dy * ddx)
        return (dx * ry - dy * rx) / speed, radius, np.hypot(rx, ry)

    # -- closest point: both stages -----------------------------------------------------
    def closest(self, points: np.ndarray, tol: float = 1e-3) -> ClosestPoints:
        """Global closest points on the curve to ``points`` (N, 2) state plane ft.

        Newton steps stop once every |du| < ``tol`` ft (default 0.001 ft, so positions are
        within the seed's 0.01 ft); an answer closer to its point than the certified radius
        of its segment is global, any other goes through the global search.  Points with no
        guess (too far), at the curve's ends, farther than the local radius of curvature,
        tied between distinct parts of the curve, or with their foot in an ill-conditioned
        range are flagged in ``reason``.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        finite = np.asarray(np.isfinite(p).all(axis=1))
        p = np.where(finite[:, None], p, self.points[0])  # NaN rows: harmless stand-in
        u = self.initial_guess(p)
        far = finite & np.isnan(u)
        u = np.where(np.isnan(u), self.u0, u)
        du = self._newton(p, np.flatnonzero(finite & ~far), u, tol)
        cross, radius, dist = self._foot(p, u)
        seg, _ = self._segment(u)
        certified = ((np.abs(du) < tol) & (u > self.u_min) & (u < self.u_max)
                     & (dist + CERT_MARGIN_FT < self.conditioning.certified[seg]))
        redo = np.flatnonzero(finite & ~far & ~certified)
        flags = np.zeros((3, len(p)), dtype=bool)   # ambiguous, unresolved, searched
        if redo.size:
            upper = np.fmin(dist[redo], self._sample_tree.query(p[redo])[0])
            found = global_closest(self._coef, self.conditioning, self.u0, self.ds, p[redo],
                                   upper)
            u[redo] = np.where(found.resolved, found.u, u[redo])
            cross[redo], radius[redo], _ = self._foot(p[redo], u[redo])
            flags[:, redo] = [found.ambiguous, ~found.resolved, np.ones(redo.size, bool)]
        return self._result(u, cross, radius, finite, far, flags)

    def ill_conditioned_at(self, u: np.ndarray) -> np.ndarray:
        """(N,) bool: u lies in an ill-conditioned (``"radius"``) range of the curve."""
        u = np.asarray(u, dtype=np.float64).reshape(-1)
        if not self.conditioning.has_flags:
            return np.zeros(len(u), dtype=bool)
        seg, _ = self._segment(u)
        return self.conditioning.flagged[seg] & np.isfinite(u)

    def ill_conditioned_between(self, u_from: np.ndarray, u_to: np.ndarray) -> np.ndarray:
        """(N,) bool: the stretch between u_from and u_to (N,) meets an ill-conditioned range
        (a box spanning it has no trustworthy length)."""
        if not self.conditioning.has_flags:
            return np.zeros(np.size(u_from), dtype=bool)
        a, _ = self._segment(np.asarray(u_from, dtype=np.float64).reshape(-1))
        b, _ = self._segment(np.asarray(u_to, dtype=np.float64).reshape(-1))
        return self.conditioning.any_flagged(a, b)

    def _result(self, u: np.ndarray, cross: np.ndarray, radius: np.ndarray,
                finite: np.ndarray, far: np.ndarray, flags: np.ndarray) -> ClosestPoints:
        ambiguous, unresolved, searched = flags
        reason = np.zeros(len(u), dtype=np.uint8)
        size = np.abs(cross)
        conditions = [
            (~finite, Invalid.NONFINITE),
            (far | (size > self.max_offset), Invalid.TOO_FAR),
            ((u <= self.u_min) | (u >= self.u_max), Invalid.BEYOND_END),
            (unresolved, Invalid.NO_CONVERGENCE),
            (ambiguous, Invalid.AMBIGUOUS),
            (self.ill_conditioned_at(u), Invalid.ILL_CONDITIONED),
            (size >= radius, Invalid.BEYOND_CURVATURE),
        ]
        for cond, code in reversed(conditions):
            if cond.any():
                reason[cond] = code
        return ClosestPoints(u=np.where(finite, u, np.nan), cross=np.where(finite, cross, np.nan),
                             radius=radius, reason=reason, global_search=searched)

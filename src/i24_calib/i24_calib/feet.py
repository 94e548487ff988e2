"""The closest points on the median for bulk conversions: :meth:`MedianCurve.closest
<i24_calib.curve.MedianCurve.closest>`'s search with each foot's frame and arc length, at
the cost of about one curve evaluation per point.

The search is the same (the same Newton iterates from the same guess, so the same u, the
same certificate and the same global stage), arranged for throughput:

1. the first Newton step starts at a guess-grid sample, so its evaluation (F, F', F'' at
   every grid sample) is done once, when the grid is built;
2. the second step evaluates the segment at its start u1 and, the step being short
   (< ``tol``), the foot's F, F', F'' follow from that evaluation (the segment is a cubic:
   its Taylor series at u1, to the orders that matter that close);
3. the foot's values give the certificate, the unit normal and the arc length at once.

Points that need more steps, whose last step leaves its segment, or that go to the global
stage are evaluated afresh.  All arrays are 1-D columns (no (N, 2) reductions).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from i24_calib.closest_global import global_closest

__all__ = ["CERT_MARGIN_FT", "NEWTON_STEPS", "BulkFeet", "FootFrames"]

#: Newton steps of the local stage at most.
NEWTON_STEPS = 6
#: Newton's foot is within ``tol`` of the critical point: keep this much inside the
#: certified radius (ft).
CERT_MARGIN_FT = 0.01
#: |d(foot equation)/du| below this is replaced by it (no division by ~0).
_FP_FLOOR = 1e-12


@dataclass(frozen=True)
class FootFrames:
    """Closest points with what a box conversion needs at each foot (NaN where u is).

    Attributes:
        closest: the :class:`~i24_calib.curve.ClosestPoints`.
        normal: (N, 2) unit left normal at u (as ``MedianCurve.frame``).
        arc: (N,) arc length S(u), ft (as ``MedianCurve.arc_length_at``).
    """

    closest: Any
    normal: np.ndarray
    arc: np.ndarray


def _step(u: np.ndarray, px: np.ndarray, py: np.ndarray, values: tuple[np.ndarray, ...],
          u_min: float, u_max: float, speed2: np.ndarray | None = None) -> np.ndarray:
    """One Newton step on (F(u) - p) . F'(u) = 0 from ``values`` = F, F', F'' at u
    (``speed2``: |F'|^2 there, if known)."""
    x, y, dx, dy, ddx, ddy = values
    rx, ry = x - px, y - py
    f = rx * dx + ry * dy
    fp = (dx * dx + dy * dy if speed2 is None else speed2) + rx * ddx + ry * ddy
    if not (np.abs(fp) > _FP_FLOOR).all():
        fp = np.where(np.abs(fp) > _FP_FLOOR, fp, _FP_FLOOR)
    return np.clip(u - f / fp, u_min, u_max)


class BulkFeet:
    """Mixin of :class:`~i24_calib.curve.MedianCurve`: :meth:`closest_frames`."""

    # provided by MedianCurve
    points: np.ndarray
    ds: float
    u0: float
    _coef: np.ndarray
    conditioning: Any
    _sample_tree: Any
    _eval_xy: Any
    _segment: Any
    _newton: Any
    _result: Any
    if TYPE_CHECKING:   # MedianCurve's (read-only) properties
        @property
        def _grid(self) -> tuple[np.ndarray, np.ndarray, float]: ...
        @property
        def u_min(self) -> float: ...
        @property
        def u_max(self) -> float: ...

    @cached_property
    def _first_step(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """The guess grid as sample numbers, padded by a border of -1 (too far, or outside),
        and (8, S) per grid sample u, x, y, x', y', x'', y'' and |F'|^2 there (the first
        step's evaluation)."""
        lo, grid, cell = self._grid
        step = max(1, int(cell / 4 / self.ds))
        u_samples = self.u0 + self.ds * step * np.arange(len(self.points[::step]))
        number = np.rint((np.nan_to_num(grid, nan=self.u0) - self.u0) / (self.ds * step))
        padded = np.full((grid.shape[0] + 2, grid.shape[1] + 2), -1, np.int64)
        padded[1:-1, 1:-1] = np.where(np.isnan(grid), -1, number)
        values = self._eval_xy(u_samples, 2)
        speed2 = values[2] * values[2] + values[3] * values[3]
        return lo, padded, cell, np.stack([u_samples, *values, speed2])

    def _sample_number(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """(N,) the guess grid's sample number of each (finite) point, -1 where none."""
        lo, padded, cell, _ = self._first_step
        ix = np.clip(np.floor((px - lo[0]) / cell), -1, padded.shape[0] - 2).astype(np.int64)
        iy = np.clip(np.floor((py - lo[1]) / cell), -1, padded.shape[1] - 2).astype(np.int64)
        return np.take(padded, (ix + 1) * padded.shape[1] + (iy + 1))

    def _polynomials(self, i: np.ndarray, t: np.ndarray
                     ) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
        """(F, F', F'' at local t of segments i, as ``_eval_xy``) and F''' / 6 per axis."""
        ax, bx, cx, dx, ay, by, cy, dy = np.take(self._coef, i, axis=1)
        t3 = 3 * t
        t6 = t3 + t3                                   # 6 t, exactly
        cx2, cy2 = 2 * cx, 2 * cy
        x, y = ax + t * (bx + t * (cx + t * dx)), ay + t * (by + t * (cy + t * dy))
        dx1, dy1 = bx + t * (cx2 + t3 * dx), by + t * (cy2 + t3 * dy)
        dx2, dy2 = cx2 + t6 * dx, cy2 + t6 * dy
        if self.ds != 1.0:                             # (x * 1.0 is x: skipped)
            inv, inv2 = 1.0 / self.ds, 1.0 / self.ds**2
            dx1, dy1, dx2, dy2 = dx1 * inv, dy1 * inv, dx2 * inv2, dy2 * inv2
            dx, dy = dx * (1.0 / self.ds**3), dy * (1.0 / self.ds**3)
        return (x, y, dx1, dy1, dx2, dy2), dx, dy

    @staticmethod
    def _shifted(values: tuple[np.ndarray, ...], jx: np.ndarray, jy: np.ndarray,
                 e: np.ndarray) -> tuple[np.ndarray, ...]:
        """F, F', F'' at u + e (|e| < tol) from those at u on one cubic (j = F''' / 6): F''
        exactly, F and F' to second and first order (off by |e|^3 |j| and 3 e^2 |j| at
        most: ~1e-15 ft at tol = 1e-3 ft)."""
        x, y, dx, dy, ddx, ddy = values
        return (x + e * (dx + e * (0.5 * ddx)), y + e * (dy + e * (0.5 * ddy)),
                dx + e * ddx, dy + e * ddy, ddx + e * (6.0 * jx), ddy + e * (6.0 * jy))

    def _foot_values(self, px: np.ndarray, py: np.ndarray, values: tuple[np.ndarray, ...],
                     i: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """From F, F', F'' at the feet (segments i, local t): cross (ft), radius of
        curvature (ft), |p - F| (ft), unit tangent (tx, ty) and arc length S (ft)."""
        x, y, dx, dy, ddx, ddy = values
        rx, ry = px - x, py - y
        speed = np.sqrt(dx * dx + dy * dy)
        inv = 1.0 / speed
        with np.errstate(divide="ignore", invalid="ignore"):
            radius = speed * speed * speed / np.abs(dx * ddy - dy * ddx)
        bounds = self.conditioning.bounds
        a0, a1, a2, a3, a4 = np.take(bounds.arc, i, axis=1)
        arc = np.take(bounds.cum, i) + t * (a0 + t * (a1 + t * (a2 + t * (a3 + t * a4))))
        return ((dx * ry - dy * rx) * inv, radius, np.sqrt(rx * rx + ry * ry), dx * inv,
                dy * inv, arc)

    def _fresh_feet(self, px: np.ndarray, py: np.ndarray, u: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
        """:meth:`_foot_values` evaluated at u (N,), and the segments."""
        i, t = self._segment(u)
        return (*self._foot_values(px, py, self._polynomials(i, t)[0], i, t), i)

    def closest_frames(self, points: np.ndarray | tuple[np.ndarray, np.ndarray],
                       tol: float = 1e-3) -> FootFrames:
        """``closest(points, tol)`` with each foot's unit normal and arc length; ``points``
        (N, 2) state plane ft, or its columns (x, y), each (N,).

        The same u (the same Newton iterates); cross and radius from the foot's values
        (within ~1e-9 ft of a fresh evaluation at state plane magnitudes), distances as
        square roots of sums of squares rather than hypot.
        """
        if isinstance(points, tuple):
            px, py = (np.asarray(c, dtype=np.float64).reshape(-1) for c in points)
        else:
            p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
            px, py = p[:, 0].copy(), p[:, 1].copy()
        n = len(px)
        finite = np.isfinite(px) & np.isfinite(py)
        every = bool(finite.all())
        if not every:                                   # NaN rows: harmless stand-in
            px = np.where(finite, px, self.points[0, 0])
            py = np.where(finite, py, self.points[0, 1])
        k = self._sample_number(px, py)
        far = finite & (k < 0)
        live = finite & ~far
        plain = every and not far.any()
        # step 1, from the grid sample
        first = np.take(self._first_step[3], np.maximum(k, 0), axis=1)
        u1 = _step(first[0], px, py, first[1:7], self.u_min, self.u_max, first[7])
        du = u1 - first[0]
        if not plain:
            u1 = np.where(live, u1, np.where(k >= 0, first[0], self.u0))
            du = np.where(live, du, 0.0)
        # step 2, whose evaluation at u1 also gives the foot
        i1, t1 = self._segment(u1)
        values, jx, jy = self._polynomials(i1, t1)
        second = live & (np.abs(du) >= tol)
        u = _step(u1, px, py, values, self.u_min, self.u_max)
        e = u - u1
        if not second.all():
            u, e = np.where(second, u, u1), np.where(second, e, 0.0)
        du = np.where(second, e, du)
        more = second & (np.abs(e) >= tol)
        i, t = i1, t1 + e * (1.0 / self.ds)           # the foot on u1's segment
        cross, radius, dist, tx, ty, arc = self._foot_values(
            px, py, self._shifted(values, jx, jy, e), i, t)
        fresh = more | (t < 0.0) | (t >= 1.0)
        if fresh.any():
            if more.any():
                du = self._newton(np.stack([px, py], axis=1), np.flatnonzero(more), u, tol, du,
                                  NEWTON_STEPS - 2)
            rows = np.flatnonzero(fresh)
            cross[rows], radius[rows], dist[rows], tx[rows], ty[rows], arc[rows], i[rows] = \
                self._fresh_feet(px[rows], py[rows], u[rows])
        certified = ((np.abs(du) < tol) & (u > self.u_min) & (u < self.u_max)
                     & (dist + CERT_MARGIN_FT < np.take(self.conditioning.certified, i)))
        redo = np.flatnonzero(live & ~certified)
        flags = np.zeros((3, n), dtype=bool)   # ambiguous, unresolved, searched
        if redo.size:
            pr = np.stack([px[redo], py[redo]], axis=1)
            upper = np.fmin(dist[redo], self._sample_tree.query(pr)[0])
            found = global_closest(self._coef, self.conditioning, self.u0, self.ds, pr, upper)
            u[redo] = np.where(found.resolved, found.u, u[redo])
            cross[redo], radius[redo], _, tx[redo], ty[redo], arc[redo], _ = \
                self._fresh_feet(px[redo], py[redo], u[redo])
            flags[:, redo] = [found.ambiguous, ~found.resolved, np.ones(redo.size, bool)]
        normal = np.stack([-ty, tx], axis=-1)
        if not every:
            normal[~finite], arc[~finite] = np.nan, np.nan
        return FootFrames(self._result(u, cross, radius, finite, far, flags), normal, arc)

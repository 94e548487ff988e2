"""The global stage of the closest-point search on the median (seed, App. 1.3, eq. 7-8):
for points whose local (Newton) answer cannot be certified, an exhaustive, pruned search
over every part of the curve that can hold the closest point.

For M points with upper bounds D (distances to points of the curve already found):

1. blocks of segments whose disc comes within D + AMBIGUITY_FT (k-d tree of block centres),
   then their segments whose own disc does;
2. branch and bound over (point, segment, t interval): an interval whose lower bound
   (distance to its midpoint minus half its length times the speed bound) exceeds the best
   distance found is dropped; one on which the squared distance is provably convex
   (f'' at the midpoint minus half the interval times a bound on |f'''|) is solved by
   bracketed Newton; one shorter than RESOLUTION_FT is taken at its midpoint; any other is
   halved;
3. per point the nearest candidate wins; it is AMBIGUOUS if another critical point farther
   than DISTINCT_FT from it lies within AMBIGUITY_FT of the same distance.

Everything is vectorized over (point, interval) pairs; points are taken in chunks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from i24_calib.conditioning import CurveConditioning

__all__ = ["AMBIGUITY_FT", "DISTINCT_FT", "GlobalClosest", "global_closest"]

#: Two closest-point candidates whose distances differ by less than this (ft) are a tie.
AMBIGUITY_FT = 0.01
#: Candidates farther apart than this (ft) are different answers (the accuracy contract).
DISTINCT_FT = 0.1
#: A candidate whose tangential residual |(F - p) . T| is below this (ft) is a critical point.
CRITICAL_RESIDUAL_FT = 1e-4
#: An interval whose half length is below this (ft) is taken at its midpoint.
RESOLUTION_FT = 1e-4
_MAX_DEPTH = 40
_SOLVE_STEPS = 60
_SOLVE_TOL_FT = 1e-7
_CHUNK = 2048


@dataclass(frozen=True)
class GlobalClosest:
    """Global closest points of M points.

    Attributes:
        u: (M,) curve parameter (ft).  distance: (M,) ft.
        ambiguous: (M,) bool, a tie between distinct parts of the curve.
        resolved: (M,) bool, False where no candidate survived (NaN u).
    """

    u: np.ndarray
    distance: np.ndarray
    ambiguous: np.ndarray
    resolved: np.ndarray


@dataclass(frozen=True)
class _Candidates:
    """Per (point, segment) candidate: point index, segment, t, distance, position, critical."""

    i: np.ndarray
    seg: np.ndarray
    t: np.ndarray
    dist: np.ndarray
    pos: np.ndarray
    critical: np.ndarray


def _eval_t(coef: np.ndarray, seg: np.ndarray, t: np.ndarray) -> list[np.ndarray]:
    """[x, y, x', y', x'', y''] of segments ``seg`` at local t (derivatives per unit t)."""
    k = coef[:, seg]
    out = []
    for axis in (0, 1):
        a, b, c, d = k[4 * axis:4 * axis + 4]
        out += [a + t * (b + t * (c + t * d)), b + t * (2 * c + 3 * t * d), 2 * c + 6 * t * d]
    return [out[0], out[3], out[1], out[4], out[2], out[5]]


def _candidate_segments(cond: CurveConditioning, p: np.ndarray,
                        reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(point, segment) pairs whose segment disc comes within ``reach`` of the point."""
    blocks, bounds = cond.blocks, cond.bounds
    pairs = cKDTree(p).sparse_distance_matrix(
        blocks.tree, float(reach.max() + blocks.radius.max()) + 1e-6, output_type="ndarray")
    i, b, dist = pairs["i"], pairs["j"], pairs["v"]
    keep = dist - blocks.radius[b] <= reach[i]
    i, b = i[keep], b[keep]
    seg = (b[:, None] * blocks.size + np.arange(blocks.size)).ravel()
    i = np.repeat(i, blocks.size)
    ok = seg < len(bounds.radius)
    i, seg = i[ok], seg[ok]
    lower = np.linalg.norm(p[i] - bounds.centre[seg], axis=1) - bounds.radius[seg]
    keep = lower <= reach[i]
    return i[keep], seg[keep]


def _solve(coef: np.ndarray, cond: CurveConditioning, p: np.ndarray, i: np.ndarray,
           seg: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> _Candidates:
    """Minimum of |F - p| on each interval where it is convex: bracketed Newton on
    g(t) = (F(t) - p) . F'(t), or an end of the interval where g does not change sign."""
    px, py = p[i, 0], p[i, 1]

    def g(t: np.ndarray, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y, dx, dy, ddx, ddy = _eval_t(coef, seg[sel], t)
        rx, ry = x - px[sel], y - py[sel]
        return rx * dx + ry * dy, dx * dx + dy * dy + rx * ddx + ry * ddy

    every = np.arange(len(i))
    g_lo, g_hi = g(lo, every)[0], g(hi, every)[0]
    t = np.where(g_lo >= 0, lo, np.where(g_hi <= 0, hi, 0.5 * (lo + hi)))
    a, b = lo.copy(), hi.copy()
    act = np.flatnonzero((g_lo < 0) & (g_hi > 0))
    for _ in range(_SOLVE_STEPS):
        if not act.size:
            break
        ta = t[act]
        gv, gp = g(ta, act)
        a[act] = np.where(gv < 0, ta, a[act])
        b[act] = np.where(gv < 0, b[act], ta)
        with np.errstate(divide="ignore", invalid="ignore"):
            tn = ta - gv / gp
        bad = ~((tn > a[act]) & (tn < b[act]))
        tn = np.where(bad, 0.5 * (a[act] + b[act]), tn)
        t[act] = tn
        moved = np.abs(tn - ta) * cond.bounds.speed_max[seg[act]] > _SOLVE_TOL_FT
        act = act[moved]
    return _finish(coef, cond, p, i, seg, t)


def _finish(coef: np.ndarray, cond: CurveConditioning, p: np.ndarray, i: np.ndarray,
            seg: np.ndarray, t: np.ndarray) -> _Candidates:
    x, y, dx, dy, _, _ = _eval_t(coef, seg, t)
    rx, ry = x - p[i, 0], y - p[i, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        resid = np.abs(rx * dx + ry * dy) / np.hypot(dx, dy)
    last = len(cond.bounds.radius) - 1
    end = ((seg == 0) & (t <= 0.0)) | ((seg == last) & (t >= 1.0))
    return _Candidates(i, seg, t, np.hypot(rx, ry), np.stack([x, y], axis=1),
                       end | (resid <= CRITICAL_RESIDUAL_FT))


def _interval_tests(coef: np.ndarray, cond: CurveConditioning, p: np.ndarray, i: np.ndarray,
                    seg: np.ndarray, tm: np.ndarray, half: np.ndarray,
                    best: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance at the midpoints (``best`` lowered by them), whether f = |F - p|^2 / 2 is
    convex on each interval (f''(tm) > half * max|f'''|, f''' = 3 F'.F'' + (F - p).F'''),
    and whether the interval is below the resolution."""
    x, y, dx, dy, ddx, ddy = _eval_t(coef, seg, tm)
    rx, ry = x - p[i, 0], y - p[i, 1]
    dist = np.hypot(rx, ry)
    np.minimum.at(best, i, dist)
    b = cond.bounds
    vmax, amax = b.speed_max[seg], b.accel_max[seg]
    f2 = dx * dx + dy * dy + rx * ddx + ry * ddy
    f3 = 3 * vmax * amax + (dist + half * vmax) * b.jerk[seg]
    return dist, f2 - half * f3 > 0, half * vmax < RESOLUTION_FT


def _branch_and_bound(coef: np.ndarray, cond: CurveConditioning, p: np.ndarray,
                      best: np.ndarray, i: np.ndarray, seg: np.ndarray) -> _Candidates:
    """Candidates of every surviving interval (``best``, (M,) upper bounds, is lowered)."""
    t_lo, t_hi = np.zeros(len(i)), np.ones(len(i))
    found = []
    for depth in range(_MAX_DEPTH):
        tm, half = 0.5 * (t_lo + t_hi), 0.5 * (t_hi - t_lo)
        dist, convex, small = _interval_tests(coef, cond, p, i, seg, tm, half, best)
        alive = dist - half * cond.bounds.speed_max[seg] <= best[i] + AMBIGUITY_FT
        done = alive & convex
        found.append(_solve(coef, cond, p, i[done], seg[done], t_lo[done], t_hi[done]))
        tiny = alive & ~convex & (small | (depth == _MAX_DEPTH - 1))
        found.append(_finish(coef, cond, p, i[tiny], seg[tiny], tm[tiny]))
        split = np.flatnonzero(alive & ~done & ~tiny)
        if not split.size:
            break
        i, seg = np.repeat(i[split], 2), np.repeat(seg[split], 2)
        t_lo = np.stack([t_lo[split], tm[split]], axis=1).ravel()
        t_hi = np.stack([tm[split], t_hi[split]], axis=1).ravel()
    return _Candidates(*(np.concatenate([getattr(f, k) for f in found])
                         for k in ("i", "seg", "t", "dist", "pos", "critical")))


def _select(c: _Candidates, m: int, u0: float, ds: float) -> GlobalClosest:
    """The nearest candidate per point, and whether a distinct critical point ties with it."""
    order = np.lexsort((c.dist, c.i))
    first = order[np.r_[True, c.i[order][1:] != c.i[order][:-1]]]
    u, dist = np.full(m, np.nan), np.full(m, np.nan)
    pos = np.full((m, 2), np.nan)
    owner = c.i[first]
    u[owner] = u0 + (c.seg[first] + c.t[first]) * ds
    dist[owner], pos[owner] = c.dist[first], c.pos[first]
    apart = np.linalg.norm(c.pos - pos[c.i], axis=1) > DISTINCT_FT
    tie = c.critical & apart & (c.dist <= dist[c.i] + AMBIGUITY_FT)
    ambiguous = np.zeros(m, dtype=bool)
    ambiguous[c.i[tie]] = True
    return GlobalClosest(u, dist, ambiguous, np.isfinite(u))


def _chunk(coef: np.ndarray, cond: CurveConditioning, u0: float, ds: float, p: np.ndarray,
           upper: np.ndarray) -> GlobalClosest:
    i, seg = _candidate_segments(cond, p, upper + AMBIGUITY_FT)
    cands = _branch_and_bound(coef, cond, p, upper.copy(), i, seg)
    return _select(cands, len(p), u0, ds)


def global_closest(coef: np.ndarray, cond: CurveConditioning, u0: float, ds: float,
                   points: np.ndarray, upper: np.ndarray) -> GlobalClosest:
    """Global closest points of ``points`` (M, 2) ft on the Hermite curve ``coef`` (8, S).

    Args:
        upper: (M,) ft, finite upper bounds on each point's distance to the curve.
    """
    parts = [_chunk(coef, cond, u0, ds, points[k:k + _CHUNK], upper[k:k + _CHUNK])
             for k in range(0, len(points), _CHUNK)]
    if not parts:
        empty = np.zeros(0)
        return GlobalClosest(empty, empty, empty.astype(bool), empty.astype(bool))
    return GlobalClosest(*(np.concatenate([getattr(r, k) for r in parts])
                           for k in ("u", "distance", "ambiguous", "resolved")))

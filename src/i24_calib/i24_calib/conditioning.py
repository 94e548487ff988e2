"""How far a median curve can be trusted: rigorous bounds per Hermite segment, the distance
within which a local closest point is certified global, and the x ranges where the curve is
bent too tightly or its parameter is too far from arc length.

Roadway x is the parameter of the *global* closest point of F to a state plane point (seed,
App. 1.3, eq. 7-8).  A local search (Newton from a guess) finds *a* critical point q at
distance d; :func:`analyse_curve` gives every segment k a radius ``certified[k]`` such that
a critical point q on segment k with d < certified[k] is the global closest point:

* local part: within arc length W of q the curvature is <= 1/R_w.  A curve whose curvature
  is <= 1/R stays outside the open discs of radius R tangent to it at q for arc length
  <= pi R (the Dubins comparison lemma), and the ball B(p, d) lies in such a disc when
  d < R_w, so no point within arc length W of q (W <= pi R_w) is closer than d;
* global part: every point farther than arc length W from q is at least ``sep`` from q
  (bounded by the discs of blocks of segments), so it is farther than d from p if sep > 2d.

The bounds come from each segment's Bezier control points (convex hull property), so they
hold between the samples too.  W is tried in tiers (fractions of the curve's max offset);
each tier is sound on its own, so the certified radius is their maximum.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "MIN_RADIUS_FT",
    "SPEED_TOLERANCE",
    "BlockIndex",
    "CurveConditioning",
    "IllConditionedRange",
    "SegmentBounds",
    "analyse_curve",
    "segment_bounds",
]

#: A median bend tighter than this (ft) folds the roadway map inside the lanes (I-24's lanes
#: reach ~80 ft from the median); on a freeway it is a fitting artefact.  Conversions whose
#: foot lies in such a range are flagged ``ILL_CONDITIONED``.
MIN_RADIUS_FT = 100.0
#: |dS/du - 1| beyond this: x is not arc length there (reported, box lengths stay right).
SPEED_TOLERANCE = 0.05
#: Flagged stretches closer than this (ft of x) are reported as one range.
RANGE_MERGE_FT = 250.0
#: Target arc length (ft) of the blocks of segments that bound the separation.
BLOCK_FT = 16.0
#: Local windows of the certificate: W = 2 * fraction * max_offset + block slack.
CERT_TIERS = (0.125, 0.25, 0.5, 1.0)
_CERT_SLACK_FT = 10.0
_REPORT_T = np.array([0.0, 0.25, 0.5, 0.75])
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)
GL_NODES = 0.5 * (_GL_X + 1.0)   # Gauss-Legendre on [0, 1]
GL_WEIGHTS = 0.5 * _GL_W
#: Speed at the nodes -> coefficients of the interpolating quartic in t (rows: t^0 .. t^4).
_SPEED_FIT = np.linalg.inv(np.vander(GL_NODES, increasing=True))


def split_coef(coef: np.ndarray) -> list[np.ndarray]:
    """Hermite coefficients (8, S) -> a, b, c, d, each (S, 2): p(t) = a + bt + ct^2 + dt^3."""
    return [np.stack([coef[j], coef[4 + j]], axis=1) for j in range(4)]


@dataclass(frozen=True)
class SegmentBounds:
    """Rigorous bounds per Hermite segment (S segments; t in [0, 1] across a segment).

    Attributes:
        centre: (S, 2) ft and radius: (S,) ft: a disc holding the segment.
        speed_max: (S,) ft per unit t: bound on |dF/dt|.  accel_max: (S,) ft: on |d2F/dt2|.
        jerk: (S,) ft: |d3F/dt3| (constant on a cubic segment).
        kappa_max: (S,) 1/ft: bound on the curvature (inf where the speed bound reaches 0).
        length: (S,) ft arc length.  cum: (S + 1,) ft arc length from the first sample.
        arc: (5, S) coefficients of the arc length within a segment, S_k(t) = t (a0 + t (a1
            + ... + t a4)): the integral of the quartic through |dF/dt| at the 5
            Gauss-Legendre nodes, so S_k(1) = length[k] (the 5-point rule).
    """

    centre: np.ndarray
    radius: np.ndarray
    speed_max: np.ndarray
    accel_max: np.ndarray
    jerk: np.ndarray
    kappa_max: np.ndarray
    length: np.ndarray
    cum: np.ndarray
    arc: np.ndarray


def _cross_max(b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """max over t in [0, 1] of |p'(t) x p''(t)| = |2 b x c + 6 t b x d + 6 t^2 c x d|, (S,)."""
    def cross(v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0]

    al, be, ga = 2 * cross(b, c), 6 * cross(b, d), 6 * cross(c, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = np.clip(np.where(ga != 0, -be / (2 * ga), 0.0), 0.0, 1.0)
    return np.max(np.abs([al, al + be + ga, al + ts * (be + ts * ga)]), axis=0)


def arc_integrand(b: np.ndarray, c: np.ndarray, d: np.ndarray, t: np.ndarray) -> np.ndarray:
    """|p'(t)| (ft per unit t) for coefficient rows (..., 2) and t broadcast against them."""
    vx = b[..., 0] + t * (2 * c[..., 0] + 3 * t * d[..., 0])
    vy = b[..., 1] + t * (2 * c[..., 1] + 3 * t * d[..., 1])
    return np.hypot(vx, vy)


def segment_bounds(coef: np.ndarray) -> SegmentBounds:
    """Bounds of every segment of Hermite coefficients (8, S) from its Bezier control points."""
    a, b, c, d = split_coef(coef)
    ctrl = np.stack([a, a + b / 3, a + (2 * b + c) / 3, a + b + c + d], axis=1)
    centre = 0.5 * (ctrl.min(axis=1) + ctrl.max(axis=1))
    radius = np.linalg.norm(ctrl - centre[:, None], axis=2).max(axis=1)
    vel = np.stack([b, b + c, b + 2 * c + 3 * d], axis=1)   # control points of p'
    speed_max = np.linalg.norm(vel, axis=2).max(axis=1)
    accel_max = np.maximum(np.linalg.norm(2 * c, axis=1), np.linalg.norm(2 * c + 6 * d, axis=1))
    speed_min = np.linalg.norm(b + c + 0.75 * d, axis=1) - 0.5 * accel_max   # |p'(1/2)| - ...
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(speed_min > 0, _cross_max(b, c, d) / np.maximum(speed_min, 1e-300) ** 3,
                         np.inf)
    kappa = np.where(np.isnan(kappa), np.inf, kappa)
    speed = arc_integrand(b[:, None], c[:, None], d[:, None], GL_NODES)   # (S, 5)
    arc = (_SPEED_FIT @ speed.T) / np.arange(1, 6)[:, None]
    length = arc.sum(axis=0)
    cum = np.concatenate([[0.0], np.cumsum(length)])
    return SegmentBounds(centre, radius, speed_max, accel_max, np.linalg.norm(6 * d, axis=1),
                         kappa, length, cum, arc)


@dataclass(frozen=True, eq=False)
class BlockIndex:
    """Blocks of ``size`` consecutive segments, each in a disc, with a k-d tree of the centres.

    Attributes:
        size: segments per block.  centre: (B, 2) ft.  radius: (B,) ft.
        start, end: (B,) ft arc length of each block's ends.  tree: cKDTree of ``centre``.
    """

    size: int
    centre: np.ndarray
    radius: np.ndarray
    start: np.ndarray
    end: np.ndarray
    tree: cKDTree


def _blocks(bounds: SegmentBounds) -> BlockIndex:
    n = len(bounds.radius)
    size = max(1, int(round(BLOCK_FT / max(float(np.median(bounds.length)), 1e-9))))
    first = np.arange(0, n, size)
    lo = np.minimum.reduceat(bounds.centre - bounds.radius[:, None], first, axis=0)
    hi = np.maximum.reduceat(bounds.centre + bounds.radius[:, None], first, axis=0)
    centre = 0.5 * (lo + hi)
    block_of = np.arange(n) // size
    reach = np.linalg.norm(bounds.centre - centre[block_of], axis=1) + bounds.radius
    radius = np.maximum.reduceat(reach, first)
    last = np.minimum(first + size, n)
    return BlockIndex(size, centre, radius, bounds.cum[first], bounds.cum[last],
                      cKDTree(centre))


def _range_max(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """max(values[lo[q] : hi[q] + 1]) per query, by a sparse table (one pass per level)."""
    out = np.empty(len(lo))
    level = np.floor(np.log2(np.maximum(hi - lo + 1, 1))).astype(np.int64)
    table, width, lev = values, 1, 0
    while True:
        sel = np.flatnonzero(level == lev)
        out[sel] = np.maximum(table[lo[sel]], table[hi[sel] - width + 1])
        if 2 * width > len(values) or not (level > lev).any():
            return out
        table = np.maximum(table[:-width], table[width:])
        width, lev = 2 * width, lev + 1


def _local_radius(bounds: SegmentBounds, window: float) -> np.ndarray:
    """R_w per segment if the window's arc reach is <= pi R_w (the lemma's range), else 0."""
    cum = bounds.cum
    j_lo = np.searchsorted(cum[1:], cum[:-1] - window, side="left")
    j_hi = np.searchsorted(cum[:-1], cum[1:] + window, side="right") - 1
    with np.errstate(divide="ignore"):
        r_w = 1.0 / _range_max(bounds.kappa_max, j_lo, j_hi)
    reach = np.maximum(cum[1:] - cum[j_lo], cum[j_hi + 1] - cum[:-1])
    return np.where(reach <= np.pi * r_w, r_w, 0.0)


def _separation(blocks: BlockIndex, pairs: np.ndarray, lower: np.ndarray, cap: float,
                window: float, n_seg: int) -> np.ndarray:
    """Per segment: a lower bound on its distance to any segment farther than ``window``."""
    a, b = pairs[:, 0], pairs[:, 1]
    length = blocks.end - blocks.start
    gap = np.maximum(blocks.start[b] - blocks.end[a], blocks.start[a] - blocks.end[b])
    far = gap > window - length[a] - length[b]
    sep = np.full(len(blocks.radius), cap)
    np.minimum.at(sep, a[far], lower[far])
    np.minimum.at(sep, b[far], lower[far])
    return sep[np.arange(n_seg) // blocks.size]


def certified_radius(bounds: SegmentBounds, blocks: BlockIndex, max_offset: float) -> np.ndarray:
    """(S,) ft: a critical point on segment k closer than this to its query is global."""
    slack = 2 * (blocks.end - blocks.start).max() + 2 * blocks.radius.max() + _CERT_SLACK_FT
    query = 2 * max_offset + 2 * blocks.radius.max() + slack
    pairs = blocks.tree.query_pairs(query, output_type="ndarray").reshape(-1, 2)
    lower = (np.linalg.norm(blocks.centre[pairs[:, 0]] - blocks.centre[pairs[:, 1]], axis=1)
             - blocks.radius[pairs[:, 0]] - blocks.radius[pairs[:, 1]])
    cap = query - 2 * blocks.radius.max()
    cert = np.zeros(len(bounds.radius))
    for frac in CERT_TIERS:
        window = 2 * frac * max_offset + slack
        sep = _separation(blocks, pairs, lower, cap, window, len(cert))
        cert = np.maximum(cert, np.minimum(_local_radius(bounds, window), 0.5 * sep))
    return cert


@dataclass(frozen=True)
class IllConditionedRange:
    """A stretch of x where the median is bent too tightly or x is far from arc length.

    Attributes:
        kind: ``"radius"`` (conversions there are flagged ILL_CONDITIONED) or ``"speed"``
            (dS/du off 1: reported; lengths are measured as arc length).
        x_start, x_end: ft of roadway x.  min_radius_ft: smallest sampled radius of curvature.
        speed_min, speed_max: sampled dS/du range.
    """

    kind: str
    x_start: float
    x_end: float
    min_radius_ft: float
    speed_min: float
    speed_max: float

    def describe(self, min_radius_ft: float = MIN_RADIUS_FT,
                 tolerance: float = SPEED_TOLERANCE) -> str:
        """One line, e.g. ``x 4,990-5,070 ft: radius of curvature down to 0.12 ft ...``."""
        where = f"x {self.x_start:,.0f}-{self.x_end:,.0f} ft"
        radius = f"radius of curvature down to {self.min_radius_ft:.3g} ft"
        speed = f"dS/du {self.speed_min:.3f}-{self.speed_max:.3f}"
        if self.kind == "radius":
            return (f"{where}: {radius} (< {min_radius_ft:g} ft), {speed}; conversions there "
                    "are flagged ILL_CONDITIONED")
        off = max(abs(self.speed_min - 1), abs(self.speed_max - 1))
        return (f"{where}: {speed} (outside 1 +- {tolerance:g}: x is not arc length, "
                f"distances along x off by up to {100 * off:.0f} %), {radius}")


@dataclass(frozen=True, eq=False)
class CurveConditioning:
    """The conditioning of one median curve (see the module docstring).

    Attributes:
        bounds: per-segment bounds.  blocks: the block index of the global search.
        certified: (S,) ft certified radius per segment.
        flagged: (S,) bool, segments inside a ``"radius"`` range.
        ranges: the ill-conditioned ranges, in x order per kind.
        min_radius_ft, speed_tolerance: the thresholds used.
    """

    bounds: SegmentBounds
    blocks: BlockIndex
    certified: np.ndarray
    flagged: np.ndarray
    ranges: tuple[IllConditionedRange, ...]
    min_radius_ft: float
    speed_tolerance: float

    def report(self) -> list[str]:
        """One line per range (empty if the curve is well conditioned)."""
        return [r.describe(self.min_radius_ft, self.speed_tolerance) for r in self.ranges]

    @cached_property
    def has_flags(self) -> bool:
        """Whether any segment lies in a ``"radius"`` range."""
        return bool(self.flagged.any())

    @cached_property
    def _flag_count(self) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(self.flagged)])

    def any_flagged(self, first: np.ndarray, last: np.ndarray) -> np.ndarray:
        """(N,) bool: a flagged segment among first..last (inclusive segment indices)."""
        lo, hi = np.minimum(first, last), np.maximum(first, last)
        return self._flag_count[hi + 1] > self._flag_count[lo]


def _sampled(coef: np.ndarray, ds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment: min radius of curvature (ft), min and max dS/du at quarter segments."""
    _, b, c, d = (v[:, None] for v in split_coef(coef))
    t = _REPORT_T
    vx, vy = (b[..., k] + t * (2 * c[..., k] + 3 * t * d[..., k]) for k in (0, 1))
    ax, ay = (2 * c[..., k] + 6 * t * d[..., k] for k in (0, 1))
    speed = np.hypot(vx, vy)
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = speed**3 / np.abs(vx * ay - vy * ax)
    radius = np.where(np.isnan(radius), 0.0, radius)
    return radius.min(axis=1), speed.min(axis=1) / ds, speed.max(axis=1) / ds


def _runs(mask: np.ndarray, merge: int) -> list[tuple[int, int]]:
    """(first, last) segment of each run of True, runs less than ``merge`` apart joined."""
    idx = np.flatnonzero(mask)
    if not idx.size:
        return []
    cut = np.flatnonzero(np.diff(idx) > merge)
    return list(zip(idx[np.r_[0, cut + 1]].tolist(), idx[np.r_[cut, idx.size - 1]].tolist(),
                    strict=True))


def _ranges(coef: np.ndarray, ds: float, u0: float, min_radius_ft: float,
            tolerance: float) -> tuple[tuple[IllConditionedRange, ...], np.ndarray]:
    radius, slow, fast = _sampled(coef, ds)
    merge = int(RANGE_MERGE_FT / ds)
    flagged = np.zeros(len(radius), dtype=bool)
    out = []
    for kind, mask in (("radius", radius < min_radius_ft),
                       ("speed", (slow < 1 - tolerance) | (fast > 1 + tolerance))):
        for i, j in _runs(mask, merge):
            out.append(IllConditionedRange(kind, u0 + i * ds, u0 + (j + 1) * ds,
                                           float(radius[i:j + 1].min()),
                                           float(slow[i:j + 1].min()), float(fast[i:j + 1].max())))
            flagged[i:j + 1] |= kind == "radius"
    return tuple(out), flagged


def analyse_curve(coef: np.ndarray, ds: float, u0: float, max_offset: float,
                  min_radius_ft: float = MIN_RADIUS_FT,
                  speed_tolerance: float = SPEED_TOLERANCE) -> CurveConditioning:
    """Bounds, certified radii and ill-conditioned ranges of Hermite coefficients (8, S)."""
    bounds = segment_bounds(coef)
    blocks = _blocks(bounds)
    ranges, flagged = _ranges(coef, ds, u0, min_radius_ft, speed_tolerance)
    return CurveConditioning(bounds, blocks, certified_radius(bounds, blocks, max_offset),
                             flagged, ranges, min_radius_ft, speed_tolerance)

"""Link tracklets into trajectories: a min-cost matching of tracklet ends to tracklet starts.

An online tracker breaks one vehicle's trajectory where it lost the vehicle (a gap in the
detections, a camera hand-off, a queue) and starts a new id when it finds it again.  Offline,
every end of a tracklet may be continued by the start of another of the same direction that
begins within ``max_gap_s`` after it (or up to ``max_overlap_s`` before it: a duplicate
born before the first one died).  The cost of a link is a squared, normalized residual of
where the end's motion puts the vehicle at the start, of lateral position, speed and
length, plus a cost per second of gap::

    dt = t0_b - t1_a,  e_x = x_b - (x_a + (v_a + v_b) dt / 2),  sigma_x^2 = s_x^2 + (s_v dt)^2
    cost = (e_x / sigma_x)^2 + (e_y / s_y)^2 + ((v_b - v_a) / s_v)^2
           + ((l_b - l_a) / (s_l max(l_a, l_b)))^2 + c_gap max(dt, 0)

Links of cost below ``max_cost`` are candidates; each end joins at most one start and each
start at most one end, the set that saves the most ``max_cost - cost`` in total (one sparse
LAPJVsp solve over the whole run, :func:`~i24_track.sparse_matching.max_weight_matching`).
Chains of links are trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i24_msgs_py.settings import check_settings, setting
from i24_track.iou import expand_ranges
from i24_track.linking.tracklets import Tracklets
from i24_track.sparse_matching import max_weight_matching

__all__ = ["LinkConfig", "Links", "candidate_links", "chain_roots", "link_tracklets"]

_NS = 1e9
#: Ends compared at once (bounds the candidate arrays of an hour).
_CHUNK = 20_000


@dataclass(frozen=True)
class LinkConfig:
    """How tracklets are linked (the costs of the module docstring).

    Attributes:
        max_gap_s: the longest gap a link bridges (s).
        max_overlap_s: how long a start may precede the end it continues (s).
        x_sigma_ft: s_x, along-road mismatch at a gap of zero (ft).
        speed_sigma_ft_s: s_v, speed mismatch; it also widens the along-road gate by
            ``s_v dt`` (ft/s).
        y_sigma_ft: s_y, lateral mismatch (ft).
        length_sigma: s_l, length mismatch as a fraction of the longer one.
        gap_cost_per_s: c_gap, cost of each second of gap.
        max_cost: candidate links cost less; an end's cost of staying unlinked.
        min_measured: trajectories with fewer measured states after linking are dropped
            (0 keeps all).
    """

    max_gap_s: float = setting(12.0, gt=0, doc="the longest gap a link bridges (s)")
    max_overlap_s: float = setting(3.0, ge=0, doc="how long a start may precede the end it "
                                   "continues (s)")
    x_sigma_ft: float = setting(4.0, gt=0, doc="along-road mismatch at zero gap (ft)")
    speed_sigma_ft_s: float = setting(10.0, gt=0, doc="speed mismatch (ft/s)")
    y_sigma_ft: float = setting(4.0, gt=0, doc="lateral mismatch (ft)")
    length_sigma: float = setting(0.25, gt=0, doc="length mismatch, fraction of the longer")
    gap_cost_per_s: float = setting(0.5, ge=0, doc="cost of each second of gap")
    max_cost: float = setting(12.0, gt=0, doc="candidate links cost less")
    min_measured: int = setting(0, ge=0, doc="shorter linked trajectories are dropped")

    def __post_init__(self) -> None:
        check_settings(self, "link")


@dataclass(frozen=True)
class Links:
    """Links between tracklets.

    Attributes:
        before, after: (L,) int64 tracklet indices: ``after[k]`` continues ``before[k]``.
        cost: (L,) float64 each link's cost.  gap_s: (L,) float64 its gap (s; < 0: overlap).
    """

    before: np.ndarray
    after: np.ndarray
    cost: np.ndarray
    gap_s: np.ndarray

    def __len__(self) -> int:
        return len(self.before)

    @classmethod
    def empty(cls) -> Links:
        """No links."""
        return cls(*(np.zeros(0, t) for t in (np.int64, np.int64, np.float64, np.float64)))


def candidate_links(tracklets: Tracklets, config: LinkConfig) -> Links:
    """Every link of cost below ``config.max_cost`` (each end against the starts of its
    direction within the time window), vectorized in chunks of ends."""
    order = np.lexsort((tracklets.t0, tracklets.direction))
    key_dir, key_t0 = tracklets.direction[order], tracklets.t0[order]
    parts = []
    for lo in range(0, len(tracklets), _CHUNK):
        a = np.arange(lo, min(lo + _CHUNK, len(tracklets)))
        d, t1 = tracklets.direction[a], tracklets.t1[a]
        first = _search(key_dir, key_t0, d, t1 - int(config.max_overlap_s * _NS), "left")
        last = _search(key_dir, key_t0, d, t1 + int(config.max_gap_s * _NS), "right")
        owner, at = expand_ranges(first, last - first)
        before, after = a[owner], order[at]
        parts.append(_costed(tracklets, before, after, config))
    if not parts:
        return Links.empty()
    return Links(*(np.concatenate(p) for p in zip(*parts, strict=True)))


def _search(key_dir: np.ndarray, key_t: np.ndarray, d: np.ndarray, t: np.ndarray,
            side: str) -> np.ndarray:
    """Positions of (d, t) in the rows sorted by (direction, t0)."""
    lo = np.searchsorted(key_dir, d, side="left")
    hi = np.searchsorted(key_dir, d, side="right")
    out = np.empty(len(d), np.int64)
    for value in np.unique(d):
        sel = d == value
        a, b = int(lo[sel][0]), int(hi[sel][0])
        out[sel] = a + np.searchsorted(key_t[a:b], t[sel], side=side)   # type: ignore[call-overload]
    return out


def _costed(tr: Tracklets, before: np.ndarray, after: np.ndarray, config: LinkConfig
            ) -> tuple[np.ndarray, ...]:
    """(before, after, cost, gap_s) of the pairs that make a link of cost < max_cost: the
    later tracklet starts after the earlier one starts and ends after it ends."""
    ok = (after != before) & (tr.t0[after] > tr.t0[before]) & (tr.t1[after] > tr.t1[before])
    before, after = before[ok], after[ok]
    dt = (tr.t0[after] - tr.t1[before]) / _NS
    tail, head = tr.tail[before], tr.head[after]
    v_mean = 0.5 * (tail[:, 5] + head[:, 5])
    sx2 = config.x_sigma_ft ** 2 + (config.speed_sigma_ft_s * dt) ** 2
    e_x = head[:, 0] - (tail[:, 0] + v_mean * dt)
    e_y = head[:, 1] - tail[:, 1]
    e_v = head[:, 5] - tail[:, 5]
    l_a, l_b = tr.size[before, 0], tr.size[after, 0]
    e_l = (l_b - l_a) / (config.length_sigma * np.maximum(np.maximum(l_a, l_b), 1e-6))
    cost = (e_x ** 2 / sx2 + (e_y / config.y_sigma_ft) ** 2
            + (e_v / config.speed_sigma_ft_s) ** 2 + e_l ** 2
            + config.gap_cost_per_s * np.maximum(dt, 0.0))
    keep = cost < config.max_cost
    return before[keep], after[keep], cost[keep], dt[keep]


def link_tracklets(tracklets: Tracklets, config: LinkConfig | None = None) -> Links:
    """The links of the matching that saves the most ``max_cost - cost``."""
    config = config or LinkConfig()
    cand = candidate_links(tracklets, config)
    chosen = max_weight_matching(cand.before, cand.after, config.max_cost - cand.cost,
                                 len(tracklets))
    chosen = chosen[np.argsort(cand.before[chosen], kind="stable")]
    return Links(cand.before[chosen], cand.after[chosen], cand.cost[chosen],
                 cand.gap_s[chosen])


def chain_roots(n: int, links: Links) -> np.ndarray:
    """(n,) int64 for each tracklet the first tracklet of its chain (pointer jumping over
    the links' predecessors: log2 of the longest chain passes)."""
    root = np.arange(n, dtype=np.int64)
    root[links.after] = links.before
    while True:
        nxt = root[root]
        if np.array_equal(nxt, root):
            return root
        root = nxt

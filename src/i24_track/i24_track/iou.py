"""Bird's-eye IoU of roadway boxes (no +1 pixel convention).

A box spans ``x .. x + length * direction`` along the road from its back-bottom-centre and
``y - width/2 .. y + width/2`` across it.  :func:`pairwise_iou` is vectorized and gated: both
sets are sorted by their x interval and only pairs whose x intervals overlap are computed.
:func:`overlap_iou` finds the same overlapping pairs by tight sweeps (each pair from the box
that starts first, no longest-box window; a set against itself: each pair once), for the
trackers' hot paths, where the order of the pairs does not matter.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

__all__ = ["DENSE_PAIRS_MAX", "DENSE_SIDE_MAX", "candidate_pairs", "dense_overlap_pairs",
           "expand_ranges", "intervals", "overlap_iou", "overlap_pairs", "pair_iou", "pairwise_iou",
           "pairwise_iou_sparse", "self_overlap_pairs", "use_dense"]

#: Up to this many (N x M) pairs, or with one side of at most ``DENSE_SIDE_MAX`` boxes,
#: candidates come from the full grid (fewer operations than sorting both sides).
DENSE_PAIRS_MAX = 4096
DENSE_SIDE_MAX = 32


def intervals(x: np.ndarray, y: np.ndarray, length: np.ndarray, width: np.ndarray,
              direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x_lo, x_hi, y_lo, y_hi) ft of each box's footprint, arrays (N,)."""
    x = np.asarray(x, dtype=np.float64)
    end = x + np.asarray(length, dtype=np.float64) * np.where(np.asarray(direction) >= 0, 1, -1)
    half = 0.5 * np.asarray(width, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    return np.minimum(x, end), np.maximum(x, end), y - half, y + half


def candidate_pairs(a_lo: np.ndarray, a_hi: np.ndarray, b_lo: np.ndarray,
                     b_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) whose x intervals overlap, by a sort-based sweep (no N x M grid)."""
    if len(a_lo) == 0 or len(b_lo) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    order = np.argsort(b_lo, kind="stable")
    b_lo_sorted = b_lo[order]
    max_len = float((b_hi - b_lo).max())
    # b can overlap a only if b_lo in (a_lo - max_len, a_hi)
    start = np.searchsorted(b_lo_sorted, a_lo - max_len, side="left")
    stop = np.searchsorted(b_lo_sorted, a_hi, side="left")
    counts = np.maximum(stop - start, 0)
    i = np.repeat(np.arange(len(a_lo)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    j = order[np.repeat(start, counts) + offsets]
    keep = b_hi[j] > a_lo[i]
    return i[keep], j[keep]


def pairwise_iou_sparse(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IoU of every overlapping pair of footprints ``a`` (N) and ``b`` (M).

    Args:
        a, b: ``intervals(...)`` tuples.
    Returns:
        (i, j, iou): pairs with iou > 0.
    """
    i, j = candidate_pairs(a[0], a[1], b[0], b[1])
    iou = pair_iou(tuple(v[i] for v in a), tuple(v[j] for v in b))
    keep = iou > 0
    return i[keep], j[keep], iou[keep]


def pair_iou(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> np.ndarray:
    """IoU (K,) of the footprints ``a[k]`` and ``b[k]`` (``intervals(...)`` tuples of equal
    length K, already paired)."""
    a_lo, a_hi, a_ylo, a_yhi = a
    b_lo, b_hi, b_ylo, b_yhi = b
    ix = np.minimum(a_hi, b_hi) - np.maximum(a_lo, b_lo)
    iy = np.minimum(a_yhi, b_yhi) - np.maximum(a_ylo, b_ylo)
    inter = np.clip(ix, 0, None) * np.clip(iy, 0, None)
    union = (a_hi - a_lo) * (a_yhi - a_ylo) + (b_hi - b_lo) * (b_yhi - b_ylo) - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def pairwise_iou(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> np.ndarray:
    """Dense (N, M) IoU matrix (zeros where footprints do not overlap)."""
    i, j, iou = pairwise_iou_sparse(a, b)
    return sparse.coo_matrix((iou, (i, j)), shape=(len(a[0]), len(b[0]))).toarray()


def expand_ranges(start: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(owner, position): ``start[k] + 0 .. counts[k] - 1`` for every k, flattened."""
    owner = np.repeat(np.arange(len(start)), counts)
    shift = np.repeat(start - (np.cumsum(counts) - counts), counts)
    return owner, np.arange(len(owner)) + shift


def _keys(lo: np.ndarray, group: np.ndarray | None) -> np.ndarray:
    """Sort keys: ``lo`` alone, or (group, lo) as complex numbers (sorted and searched
    lexicographically, real part first: exact, no offsets)."""
    if group is None:
        return lo
    return np.asarray(group, np.float64) + 1j * lo


def overlap_pairs(a_lo: np.ndarray, a_hi: np.ndarray, b_lo: np.ndarray, b_hi: np.ndarray,
                  a_group: np.ndarray | None = None, b_group: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) whose x intervals overlap (``b_lo < a_hi`` and ``a_lo < b_hi``),
    in no particular order: the b that start within an a, then the a that start within a
    b (two sweeps over sorted starts, windows as tight as the intervals; the queries go in
    sorted order, which keeps the binary searches short).  With groups (integer-valued (N,)
    and (M,), e.g. directions) only pairs of one group."""
    if len(a_lo) == 0 or len(b_lo) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    a_key, b_key = _keys(a_lo, a_group), _keys(b_lo, b_group)
    a_order = np.argsort(a_key, kind="stable")
    b_order = np.argsort(b_key, kind="stable")
    a_sorted, b_sorted = a_key[a_order], b_key[b_order]
    a_end = _keys(a_hi[a_order], None if a_group is None else a_group[a_order])
    b_end = _keys(b_hi[b_order], None if b_group is None else b_group[b_order])
    # the b starting in [a_lo, a_hi)
    start = np.searchsorted(b_sorted, a_sorted, side="left")
    owner, pos = expand_ranges(start, np.maximum(np.searchsorted(b_sorted, a_end, side="left")
                                           - start, 0))
    i1, j1 = a_order[owner], b_order[pos]
    keep = b_hi[j1] > a_lo[i1]            # only a zero-length b at a's start fails
    # the a starting in (b_lo, b_hi)
    start = np.searchsorted(a_sorted, b_sorted, side="right")
    owner, pos = expand_ranges(start, np.maximum(np.searchsorted(a_sorted, b_end, side="left")
                                           - start, 0))
    return (np.concatenate([i1[keep], a_order[pos]]),
            np.concatenate([j1[keep], b_order[owner]]))


def self_overlap_pairs(lo: np.ndarray, hi: np.ndarray, group: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Each pair (i, j), i != j, of overlapping x intervals once (i: the one that starts
    first), in no particular order; with ``group`` (N,) only pairs of one group."""
    if len(lo) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    key = _keys(lo, group)
    order = np.argsort(key, kind="stable")
    first = np.arange(1, len(lo) + 1)
    end = _keys(hi[order], None if group is None else group[order])
    stop = np.searchsorted(key[order], end, side="left")
    owner, pos = expand_ranges(first, np.maximum(stop - first, 0))
    i, j = order[owner], order[pos]
    keep = hi[j] > lo[i]                  # only a zero-length j at i's start fails
    return i[keep], j[keep]


def use_dense(n: int, m: int) -> bool:
    """Whether N x M candidates are cheaper from the full grid than by sweeps."""
    return n * m <= DENSE_PAIRS_MAX or min(n, m) <= DENSE_SIDE_MAX


def dense_overlap_pairs(a_lo: np.ndarray, a_hi: np.ndarray, b_lo: np.ndarray,
                        b_hi: np.ndarray, a_group: np.ndarray | None = None,
                        b_group: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of :func:`overlap_pairs` from the full (N, M) grid, in row order: fewer
    array operations where the grid is small (:func:`use_dense`)."""
    mask = (b_lo[None, :] < a_hi[:, None]) & (a_lo[:, None] < b_hi[None, :])
    if a_group is not None and b_group is not None:
        mask &= a_group[:, None] == b_group[None, :]
    i, j = np.nonzero(mask)
    return i.astype(np.int64), j.astype(np.int64)


def overlap_iou(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...] | None = None,
                a_group: np.ndarray | None = None, b_group: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, iou) of the overlapping footprints (iou > 0) of ``a`` (N) and ``b`` (M), the
    pairs of :func:`pairwise_iou_sparse` in no particular order; ``b`` None: ``a`` with
    itself, each pair of distinct boxes once (IoU is symmetric to the bit).  With groups
    (e.g. directions): only the pairs of one group.

    Args:
        a, b: ``intervals(...)`` tuples.
    """
    if b is None:
        n = len(a[0])
        if n < 2:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        order = np.argsort(_keys(a[0], a_group), kind="stable")
        s = tuple(v[order] for v in a)
        group = None if a_group is None else a_group[order]
        first = np.arange(1, n + 1)
        stop = np.searchsorted(_keys(s[0], group), _keys(s[1], group), side="left")
        p, q = expand_ranges(first, np.maximum(stop - first, 0))
        p, q = _across(p, q, s, s)
        iou = pair_iou(tuple(v[p] for v in s), tuple(v[q] for v in s))
        keep = np.flatnonzero(iou > 0)
        return order[p[keep]], order[q[keep]], iou[keep]
    if use_dense(len(a[0]), len(b[0])):
        i, j = dense_overlap_pairs(a[0], a[1], b[0], b[1], a_group, b_group)
    else:
        i, j = overlap_pairs(a[0], a[1], b[0], b[1], a_group, b_group)
    i, j = _across(i, j, a, b)
    iou = pair_iou(tuple(v[i] for v in a), tuple(v[j] for v in b))
    keep = np.flatnonzero(iou > 0)
    return i[keep], j[keep], iou[keep]


def _across(i: np.ndarray, j: np.ndarray, a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]
            ) -> tuple[np.ndarray, np.ndarray]:
    """The pairs whose y intervals overlap too (the others have IoU 0)."""
    ok = np.flatnonzero((a[3][i] > b[2][j]) & (b[3][j] > a[2][i]))
    return i[ok], j[ok]

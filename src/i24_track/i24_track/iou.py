"""Bird's-eye IoU of roadway boxes (no +1 pixel convention).

A box spans ``x .. x + length * direction`` along the road from its back-bottom-centre and
``y - width/2 .. y + width/2`` across it.  :func:`pairwise_iou` is vectorized and gated: both
sets are sorted by their x interval and only pairs whose x intervals overlap are computed.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

__all__ = ["candidate_pairs", "intervals", "pair_iou", "pairwise_iou", "pairwise_iou_sparse"]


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

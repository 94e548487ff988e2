"""Greedy non-maximum suppression of roadway boxes on bird's-eye IoU, vectorized.

The cameras' boxes of one vehicle are merged into the most confident one (the seed's
state-space NMS at 0.1).  Decided in rounds: a box with no undecided higher-ranked
overlapping box is kept if no kept higher-ranked box overlaps it, else suppressed.
"""

from __future__ import annotations

import numpy as np

from i24_track.iou import intervals, pairwise_iou_sparse

__all__ = ["nms"]


def nms(x: np.ndarray, y: np.ndarray, length: np.ndarray, width: np.ndarray,
        direction: np.ndarray, score: np.ndarray, threshold: float) -> np.ndarray:
    """Sorted indices of the boxes that survive (IoU > ``threshold`` suppresses)."""
    n = len(x)
    if n == 0:
        return np.zeros(0, np.int64)
    iv = intervals(x, y, length, width, direction)
    i, j, iou = pairwise_iou_sparse(iv, iv)
    rank = np.empty(n, np.int64)
    rank[np.argsort(-score, kind="stable")] = np.arange(n)
    sel = (iou > threshold) & (rank[i] < rank[j])   # i outranks j
    hi, lo = i[sel], j[sel]
    state = np.zeros(n, np.int8)                     # 0 undecided, 1 kept, -1 suppressed
    while (state == 0).any():
        undecided_hi = np.zeros(n, bool)
        np.logical_or.at(undecided_hi, lo, state[hi] == 0)
        kept_hi = np.zeros(n, bool)
        np.logical_or.at(kept_hi, lo, state[hi] == 1)
        state[(state == 0) & kept_hi] = -1
        state[(state == 0) & ~undecided_hi & ~kept_hi] = 1
    return np.flatnonzero(state == 1)

"""Greedy non-maximum suppression of roadway boxes on bird's-eye IoU, vectorized.

The cameras' boxes of one vehicle are merged into the most confident one (the seed's
state-space NMS at 0.1).  Decided in rounds: a box with no undecided higher-ranked
overlapping box is kept if no kept higher-ranked box overlaps it, else suppressed.
"""

from __future__ import annotations

import numpy as np

from i24_track.iou import intervals, overlap_iou

__all__ = ["nms"]

_UNDECIDED, _KEPT, _SUPPRESSED = 0, 1, -1


def nms(x: np.ndarray, y: np.ndarray, length: np.ndarray, width: np.ndarray,
        direction: np.ndarray, score: np.ndarray, threshold: float) -> np.ndarray:
    """Sorted indices of the boxes that survive (IoU > ``threshold`` suppresses)."""
    n = len(x)
    if n == 0:
        return np.zeros(0, np.int64)
    a, b, iou = overlap_iou(intervals(x, y, length, width, direction))   # each pair once
    rank = np.empty(n, np.int64)
    rank[np.argsort(-np.asarray(score), kind="stable")] = np.arange(n)
    sel = iou > threshold
    a, b = a[sel], b[sel]
    first = rank[a] < rank[b]
    hi, lo = np.where(first, a, b), np.where(first, b, a)          # hi outranks lo
    state = np.full(n, _KEPT, np.int8)
    state[lo] = _UNDECIDED                  # a box nothing outranks is kept at once
    while len(lo):
        above = state[hi]
        state[lo[above == _KEPT]] = _SUPPRESSED        # a kept box outranks it
        blocked = np.zeros(n, bool)                     # an undecided box outranks it
        blocked[lo[above == _UNDECIDED]] = True
        state[lo[(state[lo] == _UNDECIDED) & ~blocked[lo]]] = _KEPT
        open_ = state[lo] == _UNDECIDED
        hi, lo = hi[open_], lo[open_]
    return np.flatnonzero(state == _KEPT)

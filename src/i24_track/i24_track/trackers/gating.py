"""Candidate (track, box) pairs and their costs, gated, same direction only: the built-in
cost policies' kernels (:func:`l2_costs`, :func:`iou_costs`; registered in
:mod:`~i24_track.trackers.policies`).  Sparse throughout (sweeps along x over sorted starts).

Tracks are given at the step's stamp; a box captured ``lag`` seconds earlier is compared with
each track moved back along x by ``speed * lag`` (constant velocity, the filter's own
model), so boxes of unsynchronized cameras meet their tracks where they were.
"""

from __future__ import annotations

import numpy as np

from i24_track.iou import (
    dense_overlap_pairs,
    expand_ranges,
    intervals,
    overlap_pairs,
    pair_iou,
    use_dense,
)

__all__ = ["Pairs", "iou_costs", "l2_costs"]


def _points_within(lo: np.ndarray, hi: np.ndarray, points: np.ndarray, lo_group: np.ndarray,
                   point_group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) with ``lo[i] < points[j] < hi[i]`` of one group, in no particular
    order (from the full grid where it is small)."""
    if len(lo) == 0 or len(points) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if use_dense(len(lo), len(points)):
        mask = (lo[:, None] < points[None, :]) & (points[None, :] < hi[:, None])
        mask &= lo_group[:, None] == point_group[None, :]
        i, j = np.nonzero(mask)
        return i.astype(np.int64), j.astype(np.int64)
    order = np.argsort(points, kind="stable")
    sorted_points = points[order]
    start = np.searchsorted(sorted_points, lo, side="right")
    i, pos = expand_ranges(start, np.maximum(np.searchsorted(sorted_points, hi, side="left")
                                             - start, 0))
    j = order[pos]
    ok = lo_group[i] == point_group[j]
    return i[ok], j[ok]


Pairs = tuple[np.ndarray, np.ndarray, np.ndarray]


def _lagged(tracks: tuple[np.ndarray, ...], boxes: tuple[np.ndarray, ...],
            speed: np.ndarray | None, lag_s: np.ndarray | None
            ) -> tuple[list[np.ndarray], list[np.ndarray], bool, np.ndarray, np.ndarray, float]:
    """Both sides as float64, whether any box lags, speeds (N,), lags (M,) and the reach
    (ft) a track may have moved over the largest lag."""
    t = [np.asarray(a, np.float64) for a in tracks]
    b = [np.asarray(a, np.float64) for a in boxes]
    lagged = speed is not None and lag_s is not None and bool(np.any(lag_s))
    speed = np.asarray(speed if lagged else np.zeros(len(t[0])), np.float64)
    lag_s = np.asarray(lag_s if lagged else np.zeros(len(b[0])), np.float64)
    reach = float(np.abs(speed).max(initial=0.0) * lag_s.max(initial=0.0)) if lagged else 0.0
    return t, b, lagged, speed, lag_s, reach


def l2_costs(tracks: tuple[np.ndarray, ...], boxes: tuple[np.ndarray, ...],
             max_distance: float, speed: np.ndarray | None = None,
             lag_s: np.ndarray | None = None) -> Pairs:
    """Pairs (i, j) whose footprint centres are within ``max_distance`` ft, and that
    distance (ft), in no particular order.

    Args:
        tracks, boxes: ``(x, y, length, width, direction)`` arrays of each side (ft).
        speed: (N,) tracks' signed speed along x (ft/s); lag_s: (M,) boxes' age (s, >= 0).
            Either None: every box is of the tracks' stamp.
    """
    (tx, ty, tl, _, td), (bx, by, bl, _, bd), lagged, speed, lag_s, reach = _lagged(
        tracks, boxes, speed, lag_s)
    # Distance between footprint centres: unlike the back-bottom-centre it does not jump
    # when a camera misjudges a length (a truncated or far box).
    tc, bc = tx + 0.5 * td * tl, bx + 0.5 * bd * bl
    i, j = _points_within(tc - max_distance - reach, tc + max_distance + reach, bc, td, bd)
    dx = tc[i] - speed[i] * lag_s[j] - bc[j] if lagged else tc[i] - bc[j]
    cost = np.hypot(dx, ty[i] - by[j])
    ok = cost <= max_distance
    return i[ok], j[ok], cost[ok]


def iou_costs(tracks: tuple[np.ndarray, ...], boxes: tuple[np.ndarray, ...],
              min_iou: float, speed: np.ndarray | None = None,
              lag_s: np.ndarray | None = None) -> Pairs:
    """Pairs (i, j) of bird's-eye IoU >= ``min_iou`` (and > 0), and ``1 - IoU``, in no
    particular order; arguments as :func:`l2_costs`."""
    (tx, ty, tl, tw, td), (bx, by, bl, bw, bd), lagged, speed, lag_s, reach = _lagged(
        tracks, boxes, speed, lag_s)
    t_iv, b_iv = intervals(tx, ty, tl, tw, td), intervals(bx, by, bl, bw, bd)
    pairs = dense_overlap_pairs if use_dense(len(tx), len(bx)) else overlap_pairs
    i, j = pairs(t_iv[0] - reach, t_iv[1] + reach, b_iv[0], b_iv[1], td, bd)
    shift = speed[i] * lag_s[j] if lagged else 0.0
    moved = (t_iv[0][i] - shift, t_iv[1][i] - shift, t_iv[2][i], t_iv[3][i])
    iou = pair_iou(moved, tuple(v[j] for v in b_iv))
    cost = 1.0 - iou
    ok = (iou >= min_iou) & (iou > 0)
    return i[ok], j[ok], cost[ok]

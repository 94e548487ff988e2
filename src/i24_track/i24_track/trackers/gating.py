"""Candidate (track, box) pairs and their costs: L2 distance or 1 - bird's-eye IoU, gated,
same direction only.  Sparse throughout (a sort-based sweep along x).

Tracks are given at the step's stamp; a box captured ``lag`` seconds earlier is compared with
each track moved back along x by ``speed * lag`` (constant velocity, the filter's own
model), so boxes of unsynchronized cameras meet their tracks where they were.
"""

from __future__ import annotations

import numpy as np

from i24_track.iou import candidate_pairs, intervals, pair_iou

__all__ = ["gated_costs"]


def gated_costs(tracks: tuple[np.ndarray, ...], boxes: tuple[np.ndarray, ...], metric: str,
                max_distance: float, min_iou: float, speed: np.ndarray | None = None,
                lag_s: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Allowed pairs (i, j) and their costs.

    Args:
        tracks, boxes: ``(x, y, length, width, direction)`` arrays of each side (ft).
        speed: (N,) tracks' signed speed along x (ft/s); lag_s: (M,) boxes' age (s, >= 0).
            Either None: every box is of the tracks' stamp.
    """
    tx, ty, tl, tw, td = (np.asarray(a, np.float64) for a in tracks)
    bx, by, bl, bw, bd = (np.asarray(a, np.float64) for a in boxes)
    if speed is None or lag_s is None or not np.any(lag_s):
        speed, lag_s, reach = np.zeros(len(tx)), np.zeros(len(bx)), 0.0
    else:
        speed, lag_s = np.asarray(speed, np.float64), np.asarray(lag_s, np.float64)
        reach = float(np.abs(speed).max(initial=0.0) * lag_s.max(initial=0.0))
    if metric == "l2":
        # Distance between footprint centres: unlike the back-bottom-centre it does not jump
        # when a camera misjudges a length (a truncated or far box).
        tc, bc = tx + 0.5 * td * tl, bx + 0.5 * bd * bl
        i, j = candidate_pairs(tc - max_distance - reach, tc + max_distance + reach, bc, bc)
        cost = np.hypot(tc[i] - speed[i] * lag_s[j] - bc[j], ty[i] - by[j])
        ok = cost <= max_distance
    else:
        t_iv, b_iv = intervals(tx, ty, tl, tw, td), intervals(bx, by, bl, bw, bd)
        i, j = candidate_pairs(t_iv[0] - reach, t_iv[1] + reach, b_iv[0], b_iv[1])
        shift = speed[i] * lag_s[j]
        moved = (t_iv[0][i] - shift, t_iv[1][i] - shift, t_iv[2][i], t_iv[3][i])
        iou = pair_iou(moved, tuple(v[j] for v in b_iv))
        cost = 1.0 - iou
        ok = (iou >= min_iou) & (iou > 0)
    ok &= td[i] == bd[j]
    return i[ok], j[ok], cost[ok]

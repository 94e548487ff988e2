"""Candidate (track, box) pairs and their costs: L2 distance or 1 - bird's-eye IoU, gated,
same direction only.  Sparse throughout (a sort-based sweep along x)."""

from __future__ import annotations

import numpy as np

from i24_track.iou import candidate_pairs, intervals, pairwise_iou_sparse

__all__ = ["gated_costs"]


def gated_costs(tracks: tuple[np.ndarray, ...], boxes: tuple[np.ndarray, ...], metric: str,
                max_distance: float, min_iou: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Allowed pairs (i, j) and their costs.

    Args:
        tracks, boxes: ``(x, y, length, width, direction)`` arrays of each side.
    """
    tx, ty, tl, tw, td = tracks
    bx, by, bl, bw, bd = boxes
    if metric == "l2":
        # Distance between footprint centres: unlike the back-bottom-centre it does not jump
        # when a camera misjudges a length (a truncated or far box).
        tc, bc = tx + 0.5 * td * tl, bx + 0.5 * bd * bl
        i, j = candidate_pairs(tc - max_distance, tc + max_distance, bc, bc + 1e-9)
        cost = np.hypot(tc[i] - bc[j], ty[i] - by[j])
        ok = cost <= max_distance
    else:
        i, j, iou = pairwise_iou_sparse(intervals(tx, ty, tl, tw, td),
                                        intervals(bx, by, bl, bw, bd))
        cost = 1.0 - iou
        ok = iou >= min_iou
    ok &= td[i] == bd[j]
    return i[ok], j[ok], cost[ok]

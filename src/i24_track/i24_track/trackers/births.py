"""Rules of track birth and de-duplication in roadway coordinates.

- :func:`speed_prior`: the initial speed of a new track, from the traffic around it.
- :func:`explained`: boxes that a live track already accounts for start no track.
- :func:`duplicates`: of two tracks on one footprint the younger goes.

Each takes plain arrays (``Footprints``: x, y, length, width, direction) and returns a new
array; none changes its inputs.
"""

from __future__ import annotations

import numpy as np

from i24_track.iou import candidate_pairs, intervals, overlap_iou

__all__ = ["SAME_LANE_FT", "Footprints", "duplicates", "explained", "speed_prior"]

#: (x, y, length, width, direction) arrays (ft; direction +1 / -1) of N boxes or tracks.
Footprints = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: Lateral distance within which another track counts as in the same lane (half a lane).
SAME_LANE_FT = 6.0


def speed_prior(boxes: Footprints, tracks: Footprints, track_speed: np.ndarray,
                radius_ft: float, mean_speed: float) -> np.ndarray:
    """Initial speeds (K,) ft/s of tracks born from ``boxes``.

    The mean speed of the ``tracks`` in the same lane (|dy| < :data:`SAME_LANE_FT`) within
    ``radius_ft`` along the road, else of those of the same direction there, else
    ``direction * mean_speed``: traffic moves together, and in a queue the fitted
    free-flow mean (~109 ft/s) puts a stopped car's first prediction 11 ft off.
    """
    bx, by, _, _, bd = boxes
    tx, ty, _, _, td = tracks
    out = np.asarray(bd, np.float64) * mean_speed
    if radius_ft <= 0 or len(tx) == 0 or len(bx) == 0:
        return out
    i, j = candidate_pairs(bx - radius_ft, bx + radius_ft, tx, tx)
    ok = bd[i] == td[j]
    i, j = i[ok], j[ok]
    lane = np.abs(by[i] - ty[j]) < SAME_LANE_FT
    for sel in (np.ones(len(i), bool), lane):   # the same lane overrides the direction
        n = np.bincount(i[sel], minlength=len(bx))
        total = np.bincount(i[sel], track_speed[j[sel]], minlength=len(bx))
        out = np.where(n > 0, total / np.maximum(n, 1), out)
    return out


def explained(boxes: Footprints, tracks: Footprints, threshold: float) -> np.ndarray:
    """Mask (K,) of the boxes that overlap a track's footprint by IoU > ``threshold``.

    With the state-space NMS threshold this is the NMS rule applied between boxes and
    tracks: such a box is that track's vehicle seen again (outside its gate: a far-field
    box, a hand-off between cameras), not a new vehicle."""
    out = np.zeros(len(boxes[0]), bool)
    if len(tracks[0]) == 0 or len(out) == 0 or threshold >= 1.0:
        return out
    i, j, iou = overlap_iou(intervals(*boxes), intervals(*tracks), boxes[4], tracks[4])
    hit = iou > threshold
    out[i[hit]] = True
    return out


def duplicates(tracks: Footprints, born_ns: np.ndarray, threshold: float) -> np.ndarray:
    """Mask (N,) of the tracks that overlap an older one by IoU >= ``threshold`` (same
    direction): ByteTrack's ``remove_duplicate_stracks`` (there IoU > 0.85 in pixels), the
    older kept; of equally old ones the first."""
    out = np.zeros(len(tracks[0]), bool)
    if threshold >= 1.0 or len(out) < 2:
        return out
    a, b, iou = overlap_iou(intervals(*tracks), None, tracks[4])   # each pair once
    sel = iou >= threshold
    i, j = np.minimum(a[sel], b[sel]), np.maximum(a[sel], b[sel])
    out[np.where(born_ns[i] > born_ns[j], i, j)] = True
    return out

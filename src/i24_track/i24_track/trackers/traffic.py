"""The traffic around a track: the speed of its lane nearby, from the other tracks.

Vehicles on a freeway move with their lane: in a queue the lane stops, in a wave it slows
and starts again together.  :func:`lane_speed` gives each query footprint the mean speed of
the reference tracks in its lane in the along-road bins of ``bin_ft`` around it (its own
and the two beside it), else of its direction there, else NaN; one sort of the reference
tracks' bin keys and a few searches, no pairs.
"""

from __future__ import annotations

import numpy as np

from i24_track.trackers.births import Footprints

__all__ = ["LANE_FT", "lane_speed"]

#: Lane width (ft) of the lane index ``floor(y / LANE_FT)``.
LANE_FT = 12.0
_LANES = 1 << 10      # lane indices per direction in a key (|y| < 6,000 ft)


def lane_speed(query: Footprints, tracks: Footprints, speed: np.ndarray, bin_ft: float
               ) -> np.ndarray:
    """(K,) mean speed (ft/s) of ``tracks`` (N footprints, ``speed`` (N,) ft/s) in each
    query's lane within its bin and the two neighbouring bins of ``bin_ft`` along x, else
    in its direction there, else NaN."""
    qx, qy, _, _, qd = query
    tx, ty, _, _, td = tracks
    out = np.full(len(qx), np.nan)
    if len(qx) == 0 or len(tx) == 0:
        return out
    for lane_of in (lambda y, d: np.zeros(len(y), np.int64),      # the direction
                    lambda y, d: np.floor(y / LANE_FT).astype(np.int64) % _LANES + 1):
        t_key = _key(tx, lane_of(ty, td), td, bin_ft)
        q_key = _key(qx, lane_of(qy, qd), qd, bin_ft)
        keys, inv = np.unique(t_key, return_inverse=True)
        total = np.bincount(inv, np.asarray(speed, np.float64), minlength=len(keys))
        count = np.bincount(inv, minlength=len(keys)).astype(np.float64)
        s = np.zeros(len(qx))
        n = np.zeros(len(qx))
        for shift in (-1, 0, 1):
            at = np.clip(np.searchsorted(keys, q_key + shift), 0, len(keys) - 1)
            hit = keys[at] == q_key + shift
            s += np.where(hit, total[at], 0.0)
            n += np.where(hit, count[at], 0.0)
        out = np.where(n > 0, s / np.maximum(n, 1.0), out)   # the lane overrides
    return out


def _key(x: np.ndarray, lane: np.ndarray, direction: np.ndarray, bin_ft: float
         ) -> np.ndarray:
    """int64 key ordering (direction, lane, bin): neighbouring bins differ by 1."""
    side = (np.asarray(direction) > 0).astype(np.int64)
    return (side * (_LANES + 1) + lane) * (1 << 40) + np.floor(
        np.asarray(x, np.float64) / bin_ft).astype(np.int64) + (1 << 39)

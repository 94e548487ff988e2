"""Boxes for the vehicles the detector missed in one frame but found on either side of it.

A plate is only covered where its vehicle has a box, so every frame the detector misses a
vehicle in leaves its plate readable.  Misses are mostly single frames (noise, a passing
occlusion), so the boxes of frame k-1 are paired with those of frame k+1 (one-to-one, by
the distance of their centres, gated by the boxes' size) and each pair with no box of
frame k near its midpoint adds the midpoint box (the mean of the two boxes' corners: a
vehicle moves nearly uniformly over 0.2 s) to frame k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from i24_msgs_py.settings import check_settings, setting

__all__ = ["Boxes", "BridgeConfig", "bridge_missed", "with_bridged"]


@dataclass(frozen=True)
class BridgeConfig:
    """The gates, as fractions of a box's image size (its bounding box's diagonal)."""

    #: a k-1 box and a k+1 box are one vehicle within this
    pair_gate: float = setting(0.6, gt=0.0, le=5.0)
    #: a frame-k box this close to a pair's midpoint is that vehicle: nothing is added
    found_gate: float = setting(0.3, gt=0.0, le=5.0)

    def __post_init__(self) -> None:
        check_settings(self)


def _centres_and_sizes(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    span = corners.max(axis=1) - corners.min(axis=1)
    return corners.mean(axis=1), np.linalg.norm(span, axis=1)


def bridge_missed(before: tuple[np.ndarray, np.ndarray], now: np.ndarray,
                  after: tuple[np.ndarray, np.ndarray],
                  config: BridgeConfig = BridgeConfig()) -> tuple[np.ndarray, np.ndarray]:
    """The boxes to add to frame k: ``(corners (J, 8, 2) px, classes (J,))``.

    Args:
        before, after: frames k-1 and k+1, each ``(corners (M, 8, 2) px, classes (M,))``.
        now: frame k's corners (N, 8, 2) px.
    """
    (a, cls_a), (b, _) = before, after
    empty = (np.zeros((0, 8, 2)), np.zeros(0, np.uint8))
    if len(a) == 0 or len(b) == 0:
        return empty
    ca, sa = _centres_and_sizes(np.asarray(a, np.float64))
    cb, sb = _centres_and_sizes(np.asarray(b, np.float64))
    dist = np.linalg.norm(ca[:, None] - cb[None], axis=-1)
    gate = config.pair_gate * np.minimum(sa[:, None], sb[None])
    cost = np.where(dist <= gate, dist, 1e9)
    ia, ib = linear_sum_assignment(cost)
    ok = cost[ia, ib] < 1e9
    ia, ib = ia[ok], ib[ok]
    mid = 0.5 * (np.asarray(a, np.float64)[ia] + np.asarray(b, np.float64)[ib])
    if len(now) and len(mid):
        cm, sm = _centres_and_sizes(mid)
        cn, _ = _centres_and_sizes(np.asarray(now, np.float64))
        near = np.linalg.norm(cm[:, None] - cn[None], axis=-1).min(axis=1)
        keep = near > config.found_gate * sm
        mid, ia = mid[keep], ia[keep]
    return mid, np.asarray(cls_a)[ia]


Boxes = tuple[np.ndarray, np.ndarray]


def with_bridged(before: Boxes | None, now: Boxes | None, after: Boxes | None,
                 config: BridgeConfig = BridgeConfig()) -> tuple[Boxes | None, int]:
    """Frame k's boxes with the bridged ones added, and how many were added (``None``: no
    boxes of frame k and none bridged)."""
    own = now if now is not None else (np.zeros((0, 8, 2)), np.zeros(0, np.uint8))
    if before is None or after is None:
        return now, 0
    corners, classes = bridge_missed(before, own[0], after, config)
    if len(corners) == 0:
        return now, 0
    return (np.concatenate([np.asarray(own[0], np.float64), corners]),
            np.concatenate([np.asarray(own[1], np.uint8), classes.astype(np.uint8)])), len(corners)

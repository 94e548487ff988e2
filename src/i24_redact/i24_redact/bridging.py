"""Boxes for the vehicles the detector missed in one frame but found on either side of it.

A plate is only covered where its vehicle has a box, so every frame the detector misses a
vehicle in leaves its plate readable.  Misses are mostly short (noise, a passing
occlusion), so the boxes of a frame k-a before are paired with those of a frame k+b after
(one-to-one, by the distance of their centres, gated by the boxes' size and the gap) and
each pair with no box of frame k near its interpolation adds the interpolated box (corners
``(b * before + a * after) / (a + b)``: a vehicle moves nearly uniformly over a few tenths
of a second) to frame k.  Pairs are tried nearest first, (1, 1) then (1, 2) and (2, 1), up
to ``max_missed`` frames missed in a row.

A class is a plate's place on the face, and detectors flip classes for a frame: a box whose
matches in frames k-1 and k+1 agree on another class gets that class's plate too
(:func:`class_votes`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from i24_msgs_py.settings import check_settings, setting

__all__ = ["Boxes", "BridgeConfig", "bridge_missed", "class_votes", "with_bridged"]

Boxes = tuple[np.ndarray, np.ndarray]
_EMPTY: Boxes = (np.zeros((0, 8, 2)), np.zeros(0, np.uint8))


@dataclass(frozen=True)
class BridgeConfig:
    """The gates, as fractions of a box's image size (its bounding box's diagonal)."""

    #: a k-1 box and a k+1 box are one vehicle within this
    pair_gate: float = setting(0.6, gt=0.0, le=5.0)
    #: a frame-k box this close to a pair's midpoint is that vehicle: nothing is added
    found_gate: float = setting(0.3, gt=0.0, le=5.0)
    #: the longest run of frames a vehicle may be missed in and still be bridged
    max_missed: int = setting(2, ge=1, le=5)

    def __post_init__(self) -> None:
        check_settings(self)


def _centres_and_sizes(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    span = corners.max(axis=1) - corners.min(axis=1)
    return corners.mean(axis=1), np.linalg.norm(span, axis=1)


def bridge_missed(before: Boxes, now: np.ndarray, after: Boxes,
                  config: BridgeConfig = BridgeConfig(), gap: tuple[int, int] = (1, 1)
                  ) -> Boxes:
    """The boxes to add to frame k: ``(corners (J, 8, 2) px, classes (J,))``.

    Args:
        before, after: frames k-a and k+b, each ``(corners (M, 8, 2) px, classes (M,))``.
        now: frame k's corners (N, 8, 2) px.  gap: (a, b) frames.
    """
    (a, cls_a), (b, _) = before, after
    if len(a) == 0 or len(b) == 0:
        return _EMPTY
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    ca, sa = _centres_and_sizes(a)
    cb, sb = _centres_and_sizes(b)
    dist = np.linalg.norm(ca[:, None] - cb[None], axis=-1)
    gate = config.pair_gate * 0.5 * sum(gap) * np.minimum(sa[:, None], sb[None])
    cost = np.where(dist <= gate, dist, 1e9)
    ia, ib = linear_sum_assignment(cost)
    ok = cost[ia, ib] < 1e9
    ia, ib = ia[ok], ib[ok]
    t = gap[0] / sum(gap)
    mid = (1.0 - t) * a[ia] + t * b[ib]
    if len(now) and len(mid):
        cm, sm = _centres_and_sizes(mid)
        cn, _ = _centres_and_sizes(np.asarray(now, np.float64))
        near = np.linalg.norm(cm[:, None] - cn[None], axis=-1).min(axis=1)
        keep = near > config.found_gate * sm
        mid, ia = mid[keep], ia[keep]
    return mid, np.asarray(cls_a, np.uint8)[ia]


def _match(a: np.ndarray, b: np.ndarray, gate: float) -> np.ndarray:
    """(len(a),) index of the box of ``b`` whose centre is nearest each box of ``a`` (M, 8,
    2), or -1 beyond ``gate`` times the smaller box's size."""
    if len(a) == 0 or len(b) == 0:
        return np.full(len(a), -1)
    ca, sa = _centres_and_sizes(np.asarray(a, np.float64))
    cb, sb = _centres_and_sizes(np.asarray(b, np.float64))
    dist = np.linalg.norm(ca[:, None] - cb[None], axis=-1)
    best = np.argmin(dist, axis=1)
    ok = dist[np.arange(len(a)), best] <= gate * np.minimum(sa, sb[best])
    return np.where(ok, best, -1)


def class_votes(before: Boxes, now: Boxes, after: Boxes,
                config: BridgeConfig = BridgeConfig()) -> Boxes:
    """Copies of frame k's boxes whose matches in frames k-1 and k+1 agree on a class
    other than theirs, with that class: ``(corners (J, 8, 2), classes (J,))``."""
    ia = _match(now[0], before[0], config.pair_gate)
    ib = _match(now[0], after[0], config.pair_gate)
    cls_a = np.where(ia >= 0, np.asarray(before[1])[np.maximum(ia, 0)], -1) if len(ia) \
        else np.zeros(0, int)
    cls_b = np.where(ib >= 0, np.asarray(after[1])[np.maximum(ib, 0)], -2) if len(ib) \
        else np.zeros(0, int)
    flip = (cls_a == cls_b) & (cls_a >= 0) & (cls_a != np.asarray(now[1]))
    return np.asarray(now[0], np.float64)[flip], cls_a[flip].astype(np.uint8)


def with_bridged(before: list[Boxes], now: Boxes | None, after: list[Boxes],
                 config: BridgeConfig = BridgeConfig()) -> tuple[Boxes | None, int]:
    """Frame k's boxes with the bridged ones added, and how many were added.

    Args:
        before, after: the boxes of frames k-1, k-2, ... and k+1, k+2, ..., nearest first
            (as many as there are).  now: frame k's (None: none came).
    Returns:
        ``(boxes, added)``: frame k's own boxes, the bridged ones and the class votes'
        copies; None where frame k has none and none were bridged.
    """
    corners = [np.asarray((now or _EMPTY)[0], np.float64)]
    classes = [np.asarray((now or _EMPTY)[1], np.uint8)]
    pairs = sorted(((i, j) for i in range(1, len(before) + 1)
                    for j in range(1, len(after) + 1) if i + j - 1 <= config.max_missed),
                   key=lambda g: (sum(g), g[1]))
    for i, j in pairs:
        add, cls = bridge_missed(before[i - 1], np.concatenate(corners), after[j - 1], config,
                                 (i, j))
        corners.append(add)
        classes.append(cls)
    if now is not None and before and after:
        add, cls = class_votes(before[0], now, after[0], config)
        corners.append(add)
        classes.append(cls)
    added = sum(len(c) for c in corners[1:])
    if added == 0:
        return now, 0
    return (np.concatenate(corners), np.concatenate(classes)), added

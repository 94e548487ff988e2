"""Boxes for the vehicles the detector missed in a frame, and plates for flipped classes.

A plate is only covered where its vehicle has a box, so every frame the detector misses a
vehicle in leaves its plate readable.  Misses are mostly short (noise, a passing
occlusion), so the boxes of a frame k-a before are paired with those of a frame k+b after
(one-to-one, by the distance of their centres, gated by the boxes' size and the gap) and
each pair with no box of frame k overlapping its interpolation adds the interpolated box
(corners ``(b * before + a * after) / (a + b)``: a vehicle moves nearly uniformly over a
few tenths of a second) to frame k, with the plates of both ends' classes where they
differ.  Pairs are tried nearest first, (1, 1) then (1, 2) and
(2, 1), up to ``max_missed`` frames missed in a row.  A vehicle of frames k-2 and k-1 that
frame k has no box for (missed now, or no later frame to bridge it from yet) gets its
extrapolated box ``2 * (k-1) - (k-2)`` (:func:`extrapolate_missed`).

"Found" is an overlap, not a distance: a frame-k box is the bridged vehicle when their
bounding rectangles overlap by ``found_iou``.  (A centre distance scaled by the vehicle's
size took a car beside a semi for the semi, and left the semi's plate open.)

A class is a plate's place on the face, and detectors flip classes for a frame: a box whose
matches in the ``vote_frames`` frames on either side carry another class at least as often
as its own gets that class's plate too (:func:`class_votes`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from i24_msgs_py.settings import check_settings, setting

__all__ = ["Boxes", "BridgeConfig", "bridge_missed", "class_votes", "extrapolate_missed",
           "with_bridged"]

Boxes = tuple[np.ndarray, np.ndarray]
_EMPTY: Boxes = (np.zeros((0, 8, 2)), np.zeros(0, np.uint8))
_NO = 1e9


@dataclass(frozen=True)
class BridgeConfig:
    """The gates, as fractions of a box's image size (its bounding box's diagonal), and the
    frames looked at.  Measured on scenarios/privacy.yaml's detections (bench_redact.py)."""

    #: a box of frame k-a and one of k+b are one vehicle within this x (a + b) / 2
    pair_gate: float = setting(0.6, gt=0.0, le=5.0)
    #: ... and when the larger box is at most this many times the smaller
    size_ratio: float = setting(2.0, ge=1.0)
    #: a frame-k box whose bounding rectangle overlaps a bridged box's by this IoU is that
    #: vehicle: nothing is added
    found_iou: float = setting(0.3, gt=0.0, le=1.0)
    #: the longest run of frames a vehicle may be missed in and still be bridged.  Pairs
    #: are found without motion: with 4 on the default scenario's free flow only 35 % of
    #: the boxes added lay on a vehicle (89 % with 2), and they blacked out the road
    max_missed: int = setting(2, ge=1, le=8)
    #: the frames after k looked at (up to max_missed; a live redactor waits for them)
    lookahead_frames: int = setting(2, ge=0, le=8)
    #: add the extrapolated box of a vehicle of frames k-2 and k-1 that frame k lacks
    extrapolate: bool = setting(True)
    #: frames on either side whose classes vote on a box's plate
    vote_frames: int = setting(2, ge=1, le=8)

    def __post_init__(self) -> None:
        check_settings(self)


def _centres_and_sizes(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    span = corners.max(axis=1) - corners.min(axis=1)
    return corners.mean(axis=1), np.linalg.norm(span, axis=1)


def _rect_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, N) IoU of the bounding rectangles of boxes a (M, 8, 2) and b (N, 8, 2) px."""
    lo_a, hi_a = a.min(axis=1), a.max(axis=1)
    lo_b, hi_b = b.min(axis=1), b.max(axis=1)
    wh = np.clip(np.minimum(hi_a[:, None], hi_b[None]) - np.maximum(lo_a[:, None], lo_b[None]),
                 0.0, None)
    inter = wh[..., 0] * wh[..., 1]
    area_a, area_b = np.prod(hi_a - lo_a, axis=1), np.prod(hi_b - lo_b, axis=1)
    return inter / np.maximum(area_a[:, None] + area_b[None] - inter, 1e-9)


def _pair(a: np.ndarray, b: np.ndarray, frames: int, config: BridgeConfig
          ) -> tuple[np.ndarray, np.ndarray]:
    """Indices (ia, ib) pairing boxes a (M, 8, 2) with b (N, 8, 2), ``frames`` apart, one
    to one by centre distance within the gates."""
    ca, sa = _centres_and_sizes(a)
    cb, sb = _centres_and_sizes(b)
    dist = np.linalg.norm(ca[:, None] - cb[None], axis=-1)
    small, large = np.minimum(sa[:, None], sb[None]), np.maximum(sa[:, None], sb[None])
    ok = (dist <= config.pair_gate * 0.5 * frames * small) & \
        (large <= config.size_ratio * small)
    cost = np.where(ok, dist, _NO)
    ia, ib = linear_sum_assignment(cost)
    keep = cost[ia, ib] < _NO
    return ia[keep], ib[keep]


def _not_found(boxes: np.ndarray, now: np.ndarray, config: BridgeConfig) -> np.ndarray:
    """(J,) bool: boxes (J, 8, 2) that no box of ``now`` (N, 8, 2) overlaps by found_iou."""
    if len(now) == 0 or len(boxes) == 0:
        return np.ones(len(boxes), bool)
    return _rect_iou(boxes, np.asarray(now, np.float64)).max(axis=1) < config.found_iou


def _moved(first: Boxes, second: Boxes, now: np.ndarray, times: tuple[int, int],
           config: BridgeConfig) -> Boxes:
    """The boxes at frame k (time 0) of the vehicles of ``first`` (at frame ``times[0]``,
    relative to k) paired in ``second`` (at ``times[1]``), moved uniformly, that ``now``
    has no box for."""
    (a, cls_a), (b, cls_b) = first, second
    if len(a) == 0 or len(b) == 0:
        return _EMPTY
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    ia, ib = _pair(a, b, times[1] - times[0], config)
    t = -times[0] / (times[1] - times[0])
    boxes = (1.0 - t) * a[ia] + t * b[ib]
    keep = _not_found(boxes, now, config)
    boxes, ca = boxes[keep], np.asarray(cls_a, np.uint8)[ia][keep]
    cb = np.asarray(cls_b, np.uint8)[ib][keep]
    differ = ca != cb                  # one of the two flipped: the box carries both plates
    return np.concatenate([boxes, boxes[differ]]), np.concatenate([ca, cb[differ]])


def bridge_missed(before: Boxes, now: np.ndarray, after: Boxes,
                  config: BridgeConfig = BridgeConfig(), gap: tuple[int, int] = (1, 1)
                  ) -> Boxes:
    """The boxes to add to frame k: ``(corners (J, 8, 2) px, classes (J,))``.

    Args:
        before, after: frames k-a and k+b, each ``(corners (M, 8, 2) px, classes (M,))``.
        now: frame k's corners (N, 8, 2) px.  gap: (a, b) frames.
    """
    return _moved(before, after, now, (-gap[0], gap[1]), config)


def extrapolate_missed(older: Boxes, newer: Boxes, now: np.ndarray,
                       config: BridgeConfig = BridgeConfig()) -> Boxes:
    """The boxes to add to frame k for the vehicles of frames k-2 (``older``) and k-1
    (``newer``) that ``now`` (N, 8, 2) px lacks: ``2 * newer - older``."""
    return _moved(older, newer, now, (-2, -1), config)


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


def class_votes(before: Sequence[Boxes], now: Boxes, after: Sequence[Boxes],
                config: BridgeConfig = BridgeConfig()) -> Boxes:
    """Copies of frame k's boxes, one per other class that their matches in the nearest
    ``vote_frames`` frames before and after carry at least as often as the box's own (which
    votes too), with that class: ``(corners (J, 8, 2), classes (J,))``.

    Args:
        before, after: the boxes of frames k-1, k-2, ... and k+1, k+2, ..., nearest first.
    """
    corners, own = np.asarray(now[0], np.float64), np.asarray(now[1], np.int64)
    n = config.vote_frames
    votes = np.zeros((len(own), 256), np.int64)          # classes are uint8
    rows = np.arange(len(own))
    votes[rows, own] = 1
    for frames in (before[:n], after[:n]):
        for d, (other, classes) in enumerate(frames, start=1):
            # d frames away: the one-frame gate (pair_gate) widened by half of it a frame
            hit = _match(corners, other, config.pair_gate * 0.5 * (d + 1))
            found = hit >= 0
            np.add.at(votes, (rows[found], np.asarray(classes, np.int64)[hit[found]]), 1)
    wins = (votes >= votes[rows, own][:, None]) & (votes > 0)
    wins[rows, own] = False
    box, cls = np.nonzero(wins)
    return corners[box], cls.astype(np.uint8)


def with_bridged(before: list[Boxes], now: Boxes | None, after: list[Boxes],
                 config: BridgeConfig = BridgeConfig()) -> tuple[Boxes | None, int]:
    """Frame k's boxes with the bridged ones added, and how many were added.

    Args:
        before, after: the boxes of frames k-1, k-2, ... and k+1, k+2, ..., nearest first
            (as many as there are).  now: frame k's (None: none came).
    Returns:
        ``(boxes, added)``: frame k's own boxes, the bridged and extrapolated ones and the
        class votes' copies; None where frame k has none and none were added.
    """
    after = after[:config.lookahead_frames]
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
    if config.extrapolate and len(before) >= 2:
        add, cls = extrapolate_missed(before[1], before[0], np.concatenate(corners), config)
        corners.append(add)
        classes.append(cls)
    if now is not None and (before or after):
        add, cls = class_votes(before, now, after, config)
        corners.append(add)
        classes.append(cls)
    added = sum(len(c) for c in corners[1:])
    if added == 0:
        return now, 0
    return (np.concatenate(corners), np.concatenate(classes)), added

"""Bridging a one-frame miss: the midpoint box, nothing where the vehicle was found."""

from __future__ import annotations

import numpy as np

from i24_redact.bridging import bridge_missed, with_bridged


def _box(x: float, y: float = 100.0, size: float = 40.0) -> np.ndarray:
    """(8, 2): a box's corners spread over a size x size square at (x, y)."""
    square = np.array([[0, 0], [1, 0], [0, 1], [1, 1]] * 2, float) * size
    return square + [x, y]


def test_a_vehicle_missed_in_one_frame_gets_its_midpoint_box() -> None:
    before = (np.stack([_box(100), _box(300)]), np.array([0, 4], np.uint8))
    after = (np.stack([_box(120), _box(330)]), np.array([0, 4], np.uint8))
    now = np.stack([_box(110.5)])                   # the first vehicle found, the second not
    corners, classes = bridge_missed(before, now, after)
    np.testing.assert_allclose(corners, [_box(315)])
    assert classes.tolist() == [4]


def test_nothing_is_bridged_without_a_pair() -> None:
    before = (np.stack([_box(100)]), np.array([0], np.uint8))
    far = (np.stack([_box(400)]), np.array([0], np.uint8))      # beyond the gate
    assert len(bridge_missed(before, np.zeros((0, 8, 2)), far)[0]) == 0
    empty = (np.zeros((0, 8, 2)), np.zeros(0, np.uint8))
    assert len(bridge_missed(before, np.zeros((0, 8, 2)), empty)[0]) == 0


def test_with_bridged_adds_to_the_frames_own_boxes() -> None:
    before = (np.stack([_box(100)]), np.array([2], np.uint8))
    after = (np.stack([_box(120)]), np.array([2], np.uint8))
    own = (np.stack([_box(500)]), np.array([1], np.uint8))
    (corners, classes), n = with_bridged(before, own, after)  # type: ignore[misc]
    assert n == 1 and classes.tolist() == [1, 2]
    np.testing.assert_allclose(corners[1], _box(110))
    assert with_bridged(None, own, after) == (own, 0)
    (alone, cls), n = with_bridged(before, None, after)  # type: ignore[misc]
    assert n == 1 and cls.tolist() == [2]

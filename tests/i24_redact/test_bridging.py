"""Bridging misses: the interpolated and extrapolated boxes, nothing where the vehicle was
found, and the class votes."""

from __future__ import annotations

import numpy as np

from i24_redact.bridging import BridgeConfig, bridge_missed, class_votes, with_bridged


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
    (corners, classes), n = with_bridged([before], own, [after])  # type: ignore[misc]
    assert n == 1 and classes.tolist() == [1, 2]
    np.testing.assert_allclose(corners[1], _box(110))
    assert with_bridged([], own, [after]) == (own, 0)
    (alone, cls), n = with_bridged([before], None, [after])  # type: ignore[misc]
    assert n == 1 and cls.tolist() == [2]


def test_a_two_frame_miss_is_interpolated_at_its_place() -> None:
    """Found at k-2 (x 100) and k+1 (x 130), missed at k-1 and k: frame k is x 120."""
    k_minus_2 = (np.stack([_box(100)]), np.array([3], np.uint8))
    k_plus_1 = (np.stack([_box(130)]), np.array([3], np.uint8))
    empty = (np.zeros((0, 8, 2)), np.zeros(0, np.uint8))
    (corners, _), n = with_bridged([empty, k_minus_2], None, [k_plus_1])  # type: ignore[misc]
    assert n == 1
    np.testing.assert_allclose(corners[0], _box(120))
    none, n = with_bridged([empty, k_minus_2], None, [k_plus_1],
                           BridgeConfig(max_missed=1))
    assert (none, n) == (None, 0)


def test_a_class_flipped_for_one_frame_gets_its_neighbours_plate_too() -> None:
    before = (np.stack([_box(100), _box(300)]), np.array([0, 4], np.uint8))
    now = (np.stack([_box(110), _box(310)]), np.array([4, 4], np.uint8))   # 0 flipped to 4
    after = (np.stack([_box(120), _box(320)]), np.array([0, 4], np.uint8))
    corners, classes = class_votes([before], now, [after])
    np.testing.assert_allclose(corners, [_box(110)])
    assert classes.tolist() == [0]
    (_, all_classes), n = with_bridged([before], now, [after])  # type: ignore[misc]
    assert n == 1 and all_classes.tolist() == [4, 4, 0]
    split = (before[0], np.array([0, 4], np.uint8)), (after[0], np.array([2, 4], np.uint8))
    corners, classes = class_votes([split[0]], now, [split[1]])   # one vote each: all three
    assert classes.tolist() == [0, 2]
    np.testing.assert_allclose(corners, [_box(110)] * 2)


def test_votes_reach_past_the_next_frame_and_outvote_a_flip_at_the_last_frame() -> None:
    """The last frame of a stream has no frame after: the two before it outvote it."""
    k_1 = (np.stack([_box(100)]), np.array([1], np.uint8))
    k_2 = (np.stack([_box(90)]), np.array([1], np.uint8))
    now = (np.stack([_box(110)]), np.array([4], np.uint8))
    assert class_votes([k_1, k_2], now, [])[1].tolist() == [1]
    assert len(class_votes([k_1, k_2], now, [], BridgeConfig(vote_frames=1))[0]) == 1
    right = (now[0], np.array([1], np.uint8))
    flipped_before = (k_1[0], np.array([4], np.uint8))
    assert len(class_votes([flipped_before, k_2], right, [])[0]) == 0   # 2 votes against 1


def test_a_car_beside_a_missed_semi_does_not_count_as_finding_it() -> None:
    """Found means overlapping the bridged box, not a centre within a share of its size:
    the semi (200 px) missed at k is bridged though a car (40 px) is 50 px from its centre."""
    semi = (np.stack([_box(300, size=200)]), np.array([4], np.uint8))
    semi_after = (np.stack([_box(340, size=200)]), np.array([4], np.uint8))
    car = np.stack([_box(370, y=170)])
    corners, classes = bridge_missed(semi, car, semi_after)
    np.testing.assert_allclose(corners, [_box(320, size=200)])
    assert classes.tolist() == [4]
    found = np.stack([_box(322, size=198)])
    assert len(bridge_missed(semi, found, semi_after)[0]) == 0


def test_boxes_of_very_different_sizes_are_not_one_vehicle() -> None:
    car = (np.stack([_box(100, size=40)]), np.array([0], np.uint8))
    semi = (np.stack([_box(110, size=200)]), np.array([4], np.uint8))
    assert len(bridge_missed(car, np.zeros((0, 8, 2)), semi)[0]) == 0


def test_a_bridged_box_whose_ends_disagree_on_the_class_carries_both_plates() -> None:
    before = (np.stack([_box(100)]), np.array([4], np.uint8))
    after = (np.stack([_box(120)]), np.array([0], np.uint8))
    corners, classes = bridge_missed(before, np.zeros((0, 8, 2)), after)
    assert classes.tolist() == [4, 0]
    np.testing.assert_allclose(corners, [_box(110)] * 2)


def test_a_vehicle_of_the_two_frames_before_is_extrapolated_where_missing() -> None:
    k_2 = (np.stack([_box(100), _box(300)]), np.array([0, 2], np.uint8))
    k_1 = (np.stack([_box(110), _box(312)]), np.array([0, 2], np.uint8))
    own = (np.stack([_box(121)]), np.array([0], np.uint8))      # the first found
    (corners, classes), n = with_bridged([k_1, k_2], own, [])  # type: ignore[misc]
    assert n == 1 and classes.tolist() == [0, 2]
    np.testing.assert_allclose(corners[1], _box(324))
    assert with_bridged([k_1, k_2], own, [], BridgeConfig(extrapolate=False)) == (own, 0)

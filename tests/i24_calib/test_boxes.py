"""3D boxes: roadway -> 8 corners -> image -> roadway is exact with a consistent camera;
bad boxes are flagged, never converted silently."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from i24_calib.boxes import image_to_state_boxes
from i24_calib.calibration import Calibration, CameraSide
from i24_calib.validity import Invalid
from i24_msgs_py.errors import I24Error


def _box(x: float, y: float, length: float, width: float, height: float, d: int):
    return (np.array([x]), np.array([y]), np.array([length]), np.array([width]),
            np.array([height]), np.array([d], np.int8))


@settings(max_examples=300, deadline=None)
@given(direction=st.sampled_from([1, -1]), dx=st.floats(-120.0, 120.0),
       lane_y=st.floats(16.5, 55.0), length=st.floats(6.0, 75.0), width=st.floats(4.0, 9.0),
       height=st.floats(3.0, 15.0))
def test_roadway_box_corners_roadway_round_trip(circle_calibration: Calibration, direction: int,
                                                dx: float, lane_y: float, length: float,
                                                width: float, height: float) -> None:
    # Boxes lie wholly outside the yellow lines (|y| >= 12 + w/2), where vehicles drive.
    box = _box(2250.0 + dx, direction * lane_y, length, width, height, direction)
    corners, reason = circle_calibration.roadway_to_image("P01C01", direction, *box)
    assert reason[0] == 0
    back = circle_calibration.image_to_roadway("P01C01", direction, corners)
    assert back.reason[0] == 0
    got = np.array([back.x[0], back.y[0], back.length[0], back.width[0], back.height[0]])
    want = np.array([b[0] for b in box[:5]])
    assert np.abs(got - want).max() <= 0.01
    assert back.direction[0] == direction


def test_corner_order_matches_the_documented_names(circle_calibration: Calibration) -> None:
    from i24_calib.boxes import roadway_to_state_corners

    corners, _ = roadway_to_state_corners(*_box(2250.0, 30.0, 20.0, 6.0, 5.0, 1),
                                          circle_calibration.roadway)
    road = circle_calibration.roadway.state_to_roadway(corners[0, :, :2])
    # fbr fbl bbr bbl: front at x + l, "left" is towards the median (smaller |y|)
    np.testing.assert_allclose(road.x[:4], [2270, 2270, 2250, 2250], atol=1e-6)
    np.testing.assert_allclose(road.y[:4], [33, 27, 33, 27], atol=1e-6)
    np.testing.assert_allclose(corners[0, 4:, 2], 5.0)


def test_front_back_swapped_labels_keep_the_back_reference(
        circle_calibration: Calibration) -> None:
    box = _box(2250.0, 30.0, 20.0, 6.0, 5.0, 1)
    corners, _ = circle_calibration.roadway_to_image("P01C01", 1, *box)
    swapped = corners[:, [2, 3, 0, 1, 6, 7, 4, 5]]
    back = circle_calibration.image_to_roadway("P01C01", 1, swapped)
    assert back.x[0] == pytest.approx(2250.0, abs=0.01)
    assert back.length[0] == pytest.approx(20.0, abs=0.01)


def test_bad_boxes_are_flagged(circle_calibration: Calibration) -> None:
    good, _ = circle_calibration.roadway_to_image("P01C01", 1, *_box(2250, 30, 15, 6, 5, 1))
    nan = good.copy()
    nan[0, 3, 1] = np.nan
    inf = good.copy()
    inf[0, 0, 0] = np.inf
    flat = np.repeat(good[:, :1], 8, axis=1)        # all corners at one pixel
    sky = good.copy()
    sky[0, :4, 1] = -5000.0                         # bottom corners far above the horizon
    result = circle_calibration.image_to_roadway(
        "P01C01", 1, np.concatenate([good, nan, inf, flat, sky]))
    assert result.reason.tolist() == [Invalid.OK, Invalid.NONFINITE, Invalid.NONFINITE,
                                      Invalid.DEGENERATE, Invalid.ABOVE_HORIZON]
    assert np.isnan(result.x[1:]).all()


def test_non_positive_sizes_are_flagged(circle_calibration: Calibration) -> None:
    _, reason = circle_calibration.roadway_to_image(
        "P01C01", 1, np.array([2250.0, 2250.0]), np.array([30.0, 30.0]),
        np.array([15.0, -3.0]), np.array([6.0, 6.0]), np.array([5.0, 5.0]), np.array([1, 1]))
    assert reason.tolist() == [Invalid.OK, Invalid.DEGENERATE]


def test_undefined_homography_gives_an_explicit_invalid_result(
        circle_calibration: Calibration) -> None:
    nan_side = CameraSide("P02C01", 1, np.full((3, 3), np.nan), np.full((3, 4), np.nan))
    cal = Calibration(circle_calibration.roadway, {nan_side.name: nan_side})
    result = cal.image_to_roadway("P02C01", 1, np.zeros((3, 8, 2)))
    assert (result.reason == Invalid.NO_HOMOGRAPHY).all() and not nan_side.valid
    with pytest.raises(I24Error, match="no camera-side P02C01_WB"):
        cal.image_to_roadway("P02C01", -1, np.zeros((1, 8, 2)))


def test_height_fit_recovers_the_height(circle_calibration: Calibration) -> None:
    side = circle_calibration.side("P01C01", 1)
    heights = np.array([2.0, 6.5, 13.0, 18.0])
    n = len(heights)
    box = (np.full(n, 2250.0), np.full(n, 30.0), np.full(n, 20.0), np.full(n, 7.0), heights,
           np.ones(n, np.int8))
    corners, _ = circle_calibration.roadway_to_image("P01C01", 1, *box)
    state = image_to_state_boxes(corners, side.h, side.p)
    np.testing.assert_allclose(state.height, heights, atol=1e-8)

"""3D boxes: roadway -> 8 corners -> image -> roadway is exact with a consistent camera;
bad boxes are flagged, never converted silently."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from i24_calib.boxes import (
    BOTTOM,
    TOP,
    StateBoxes,
    image_to_state_boxes,
    roadway_to_state_corners,
    state_to_roadway_boxes,
)
from i24_calib.calibration import Calibration, CameraSide
from i24_calib.curve import MedianCurve
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid
from i24_msgs_py.classes import MEAN_SIZE_FT, VehicleClass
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


# -- length as arc length, on a curve whose parameter is not arc length ----------------------
def _slowed_circle(radius: float = 3000.0, length: float = 4000.0, wobble: float = 0.3,
                   period: float = 400.0
                   ) -> tuple[RoadwaySystem, Callable[[np.ndarray], np.ndarray]]:
    """A circle whose parameter u runs at dS/du = 1 + wobble cos(2 pi u / period) (0.7-1.3);
    returns the system and S(u) (exact arc length)."""
    def arc(u: np.ndarray) -> np.ndarray:
        return u + wobble * period / (2 * np.pi) * np.sin(2 * np.pi * u / period)

    u = np.arange(0.0, length + 0.5)
    theta = arc(u) / radius
    speed = 1 + wobble * np.cos(2 * np.pi * u / period)
    pts = np.column_stack([1.77e6 + radius * np.sin(theta), 6.2e5 + radius * (1 - np.cos(theta))])
    tan = np.column_stack([np.cos(theta), np.sin(theta)]) * speed[:, None]
    return RoadwaySystem(MedianCurve(pts, tan), eb_side=1), arc


def test_length_is_arc_length_not_a_parameter_difference() -> None:
    system, arc = _slowed_circle()
    u_back, length, y, width = 1000.0, 40.0, 30.0, 6.0
    grid = np.arange(900.0, 1100.0, 1e-4)
    u_front = np.interp(arc(u_back) + length, arc(grid), grid)   # the foot 40 ft further on
    assert abs((u_front - u_back) - length) > 5.0                # du is far from the length
    pos, _, normal = system.curve.frame(np.array([u_front, u_back]))
    centre = pos + y * normal
    half = 0.5 * width * normal
    # fbr fbl bbr bbl; EB (left of the curve) drives with the median (left side) at -normal
    footprint = np.stack([centre[0] + half[0], centre[0] - half[0],
                          centre[1] + half[1], centre[1] - half[1]])[None]
    boxes = StateBoxes(footprint, np.array([5.0]), np.zeros(1, np.uint8))
    rb = state_to_roadway_boxes(boxes, system)
    assert rb.reason[0] == 0
    assert rb.x[0] == pytest.approx(u_back, abs=1e-6)
    assert rb.length[0] == pytest.approx(length, abs=1e-3)
    assert rb.width[0] == pytest.approx(width, abs=1e-3)
    corners, reason = roadway_to_state_corners(rb.x, rb.y, rb.length, rb.width, rb.height,
                                               rb.direction, system)
    assert reason[0] == 0
    np.testing.assert_allclose(corners[0, :4, :2], footprint[0], atol=1e-3)


def test_curve_arc_length_inverts() -> None:
    system, arc = _slowed_circle()
    curve = system.curve
    u = np.array([3.7, 1000.0, 2345.6, 3999.0])
    np.testing.assert_allclose(curve.arc_length_at(u), arc(u), atol=1e-6)
    np.testing.assert_allclose(curve.param_at_arc(arc(u)), u, atol=1e-9)
    assert curve.arc_length(1000.0, 1400.0) == pytest.approx(arc(1400.0) - arc(1000.0), abs=1e-6)


# -- a negative fitted height falls back to the class height ---------------------------------
def test_negative_height_takes_the_class_height(circle_calibration: Calibration) -> None:
    box = _box(2250.0, 30.0, 20.0, 6.0, 5.0, 1)
    good, _ = circle_calibration.roadway_to_image("P01C01", 1, *box)
    upside = good.copy()
    upside[:, TOP] = 2 * good[:, BOTTOM] - good[:, TOP]         # tops drawn below the bottoms
    corners = np.concatenate([good, upside])
    refused = circle_calibration.image_to_roadway("P01C01", 1, corners)
    assert refused.reason.tolist() == [Invalid.OK, Invalid.DEGENERATE]
    kept = circle_calibration.image_to_roadway("P01C01", 1, corners,
                                               classes=np.array([VehicleClass.SEDAN] * 2))
    assert kept.reason.tolist() == [Invalid.OK, Invalid.OK]
    assert kept.height_from_class.tolist() == [False, True]
    assert int(kept.height_from_class.sum()) == 1              # counted
    assert kept.height[1] == pytest.approx(MEAN_SIZE_FT[VehicleClass.SEDAN][2])
    np.testing.assert_allclose([kept.x[1], kept.y[1], kept.length[1], kept.width[1]],
                               [2250.0, 30.0, 20.0, 6.0], atol=0.01)
    with pytest.raises(I24Error, match="unknown vehicle class id 42"):
        circle_calibration.image_to_roadway("P01C01", 1, corners, classes=np.array([0, 42]))

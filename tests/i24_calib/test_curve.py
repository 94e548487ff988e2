"""Closest point on the median and state plane <-> roadway, with known answers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid

from ..geometry_fixtures import ARC_FT, RADIUS_FT, circle_curve


def test_closest_point_on_a_circle_is_exact() -> None:
    curve = circle_curve()
    u = np.array([10.0, 1000.0, 2500.0, 3990.0])
    offset = np.array([-80.0, 0.0, 35.5, 79.0])  # + = left = towards the centre
    pos, _, normal = curve.frame(u)
    cp = curve.closest(pos + offset[:, None] * normal)
    np.testing.assert_allclose(cp.u, u, atol=1e-6)
    np.testing.assert_allclose(cp.cross, offset, atol=1e-6)
    np.testing.assert_allclose(cp.radius, RADIUS_FT, rtol=1e-4)
    assert (cp.reason == 0).all()


def test_arc_length_parameter() -> None:
    assert abs(circle_curve().arc_length(100.0, 3100.0) - 3000.0) < 1e-3


@settings(max_examples=200, deadline=None)
@given(st.floats(5.0, ARC_FT - 5.0), st.floats(-80.0, 80.0))
def test_state_roadway_state_round_trip(x: float, y: float) -> None:
    system = RoadwaySystem(circle_curve(), eb_side=-1)
    state, reason = system.roadway_to_state(np.array([x]), np.array([y]))
    back = system.roadway_to_state(*_xy(system.state_to_roadway(state)))[0]
    assert reason[0] == 0
    assert np.linalg.norm(back - state) <= 0.01


def _xy(rp):
    return rp.x, rp.y


def test_flags_bad_points() -> None:
    curve = circle_curve()
    system = RoadwaySystem(curve)
    start, _, normal = curve.frame(np.array([0.0]))
    before = start - 50 * np.array([[1.0, 0.0]])           # beyond the start
    far = curve.position(np.array([2000.0])) + 500 * curve.frame(np.array([2000.0]))[2]
    centre = np.array([[1.77e6, 6.2e5 + RADIUS_FT]])       # farther than the radius
    pts = np.concatenate([[[np.nan, 1.0]], before, far, centre + [[0.0, -150.0]]])
    wide = RoadwaySystem(curve.__class__(curve.points, curve.tangents, max_offset=4000.0))
    reasons = system.state_to_roadway(pts).reason
    assert reasons[0] == Invalid.NONFINITE
    assert reasons[1] == Invalid.BEYOND_END
    assert reasons[2] == Invalid.TOO_FAR
    theta = 0.5
    towards_arc = np.array([[np.sin(theta), -np.cos(theta)]])
    inside = wide.state_to_roadway(centre + 0.5 * RADIUS_FT * towards_arc)
    assert inside.reason[0] == 0
    assert abs(inside.x[0] - theta * RADIUS_FT) < 1e-6
    assert abs(inside.y[0] - 0.5 * RADIUS_FT) < 1e-6
    past_centre = wide.state_to_roadway(centre - 0.3 * RADIUS_FT * towards_arc)
    assert past_centre.reason[0] in (Invalid.BEYOND_CURVATURE, Invalid.BEYOND_END)
    outside = wide.state_to_roadway(centre + 2.2 * RADIUS_FT * towards_arc)  # 1.2 R out
    assert outside.reason[0] == Invalid.BEYOND_CURVATURE
    assert normal.shape == (1, 2)


def test_yellow_lines_land_at_12_ft(circle_system: RoadwaySystem) -> None:
    curve = circle_system.curve
    x = np.array([500.0, 2500.0])
    pos, _, normal = curve.frame(x)
    eb_line = pos + (-1 * 10.0) * normal   # EB is right of the curve (eb_side = -1), 10 ft
    wb_line = pos + 9.0 * normal
    rp = circle_system.state_to_roadway(np.concatenate([eb_line, wb_line]))
    np.testing.assert_allclose(rp.y, [12, 12, -12, -12], atol=1e-6)
    assert (rp.reason == 0).all()


@settings(max_examples=100, deadline=None)
@given(x=st.floats(5.0, ARC_FT - 5.0), side=st.sampled_from([-1, 1]), y=st.floats(12.5, 80.0))
def test_round_trip_with_yellow_shift(circle_system: RoadwaySystem, x: float, side: int,
                                      y: float) -> None:
    state, _ = circle_system.roadway_to_state(np.array([x]), np.array([side * y]))
    rp = circle_system.state_to_roadway(state)
    assert rp.reason[0] == 0
    assert abs(rp.x[0] - x) <= 0.01 and abs(rp.y[0] - side * y) <= 0.01

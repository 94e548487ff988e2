"""The median's conditioning: sound segment bounds, the load-time report of ill-conditioned
x ranges (radius of curvature, dS/du spread) and the reasons it puts on conversions."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_calib.conditioning import MIN_RADIUS_FT, segment_bounds
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid

from ..geometry_fixtures import circle_curve
from .curve_fixtures import perturbed

WIGGLE_X, WIGGLE_FT = 2000.0, 60.0
TRUSTED_X_FT = 21_500.0


@pytest.fixture(scope="module")
def wiggled_calibration(circle_calibration: Calibration) -> Calibration:
    curve = perturbed(circle_curve(), WIGGLE_X, WIGGLE_FT)
    return Calibration(RoadwaySystem(curve, eb_side=-1), dict(circle_calibration.sides))


def test_segment_bounds_hold_between_the_samples(
        wiggled_calibration: Calibration) -> None:
    curve = wiggled_calibration.roadway.curve
    k = np.arange(int(WIGGLE_X) - 20, int(WIGGLE_X + WIGGLE_FT) + 20)   # the wiggle's segments
    b = segment_bounds(curve._coef[:, k])
    t = np.linspace(0.0, 1.0 - 1e-9, 201)   # each segment's own polynomial (C1 at samples)
    u = curve.u0 + (k[:, None] + t) * curve.ds
    pos, der, _ = curve.evaluate(u.ravel())
    pos, der = pos.reshape(*u.shape, 2), der.reshape(*u.shape, 2) * curve.ds
    assert (np.linalg.norm(pos - b.centre[:, None], axis=2) <= b.radius[:, None] + 1e-9).all()
    assert (np.linalg.norm(der, axis=2) <= b.speed_max[:, None] + 1e-9).all()
    kappa = 1.0 / curve.radius_of_curvature(u.ravel()).reshape(u.shape)
    assert (kappa <= b.kappa_max[:, None] * (1 + 1e-9)).all()
    length = np.linalg.norm(np.diff(pos, axis=1), axis=2).sum(axis=1)
    smooth = b.kappa_max < 0.01        # 5-point Gauss-Legendre: exact on road-like segments
    np.testing.assert_allclose(b.length[smooth], length[smooth], rtol=1e-7)
    np.testing.assert_allclose(b.length, length, rtol=5e-3)


def test_load_reports_the_ill_conditioned_range(wiggled_calibration: Calibration,
                                                tmp_path: Path,
                                                caplog: pytest.LogCaptureFixture) -> None:
    wiggled_calibration.save(tmp_path / "cal")
    with caplog.at_level(logging.WARNING, logger="i24_calib.calibration"):
        cal = Calibration.load(tmp_path / "cal")
    report = caplog.text
    assert "the median spline is ill-conditioned in 2 x range(s)" in report
    assert "x 2,000-2,060 ft: radius of curvature down to 0.1" in report
    assert "(< 100 ft)" in report and "flagged ILL_CONDITIONED" in report
    assert "x is not arc length" in report
    radius, speed = cal.roadway.curve.conditioning.ranges
    assert (radius.kind, speed.kind) == ("radius", "speed")
    assert radius.x_start >= WIGGLE_X - 1 and radius.x_end <= WIGGLE_X + WIGGLE_FT + 1
    assert radius.min_radius_ft < 0.3                   # a radius of curvature of 0.3 ft ...
    assert speed.speed_min < 0.9 and speed.speed_max > 3.9   # ... and dS/du from 0.8 to 10


def test_a_good_curve_reports_nothing(circle_calibration: Calibration, tmp_path: Path,
                                      caplog: pytest.LogCaptureFixture) -> None:
    circle_calibration.save(tmp_path / "cal")
    with caplog.at_level(logging.WARNING, logger="i24_calib.calibration"):
        cal = Calibration.load(tmp_path / "cal")
    assert cal.roadway.curve.conditioning.ranges == () and "ill-conditioned" not in caplog.text


def test_conversions_in_the_range_are_flagged(wiggled_calibration: Calibration) -> None:
    system = wiggled_calibration.roadway
    x = np.array([1500.0, WIGGLE_X + 10.0, WIGGLE_X + 45.0, 2500.0])
    y = np.array([-40.0, -40.0, -40.0, -40.0])
    state, reason = system.roadway_to_state(x, y)
    assert reason.tolist() == [0, Invalid.ILL_CONDITIONED, Invalid.ILL_CONDITIONED, 0]
    back = system.state_to_roadway(state)
    assert back.reason[0] == 0 and back.reason[3] == 0
    assert abs(back.x[0] - 1500.0) < 1e-3 and abs(back.y[3] + 40.0) < 1e-3


def test_thresholds_are_settings(circle_calibration: Calibration) -> None:
    curve = circle_curve()
    strict = curve.__class__(curve.points, curve.tangents, min_radius_ft=4000.0)
    assert curve.conditioning.ranges == ()
    (only,) = strict.conditioning.ranges
    assert only.kind == "radius" and only.min_radius_ft == pytest.approx(3000.0, rel=1e-3)
    assert MIN_RADIUS_FT == 100.0


@pytest.mark.data
def test_real_median_is_reported_beyond_the_trusted_range(real_calibration: Calibration,
                                                          i24_data: Path,
                                                          caplog: pytest.LogCaptureFixture
                                                          ) -> None:
    ranges = real_calibration.roadway.curve.conditioning.ranges
    assert ranges and all(r.kind == "speed" for r in ranges)   # never bent under 100 ft
    assert min(r.x_start for r in ranges) > TRUSTED_X_FT       # the data's trusted range
    assert min(r.speed_min for r in ranges) == pytest.approx(0.32, abs=0.01)
    assert min(r.min_radius_ft for r in ranges) == pytest.approx(162.0, abs=1.0)  # the kink
    with caplog.at_level(logging.WARNING, logger="i24_calib.calibration"):
        Calibration.load(i24_data / "calibration_P01_P40")
    assert "x 23,320-26,872 ft: dS/du 0.323-1.077" in caplog.text

"""The closest point on the median is the global one or carries a reason, on ill-conditioned
curves too (issue #17 item 5): checked against a dense brute-force search."""

from __future__ import annotations

import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_calib.curve import MedianCurve
from i24_calib.validity import Invalid, describe

from ..geometry_fixtures import circle_curve
from .curve_fixtures import around, hairpin, miss_ft, perturbed

#: A converted point is never farther than this from the true closest point (ft).
ACCEPT_FT = 0.1
WIGGLE_X, WIGGLE_FT = 5000.0, 60.0


def _check(curve: MedianCurve, points: np.ndarray, u_lo: float, u_hi: float) -> np.ndarray:
    """Assert no converted point misses the dense search's foot by > ACCEPT_FT; reasons."""
    cp = curve.closest(points)
    ok = cp.reason == Invalid.OK
    miss = miss_ft(curve, cp, points, u_lo, u_hi)
    wrong = ok & (miss > ACCEPT_FT)
    assert not wrong.any(), (f"{wrong.sum()} converted points off by up to "
                             f"{miss[wrong].max():.2f} ft; {describe(cp.reason)}")
    return cp.reason


@pytest.fixture(scope="module")
def wiggled(real_calibration: Calibration) -> MedianCurve:
    return perturbed(real_calibration.roadway.curve, WIGGLE_X, WIGGLE_FT)


@pytest.mark.data
def test_wiggled_real_median_is_never_wrong(wiggled: MedianCurve) -> None:
    points = around(wiggled, WIGGLE_X - 300, WIGGLE_X + 300, 100.0, 12_000)
    reason = _check(wiggled, points, WIGGLE_X - 700, WIGGLE_X + 700)
    counts = describe(reason)
    assert counts["OK"] > 9_000                      # most points are still converted
    assert counts["ILL_CONDITIONED"] > 600          # feet inside the wiggle: refused
    assert set(counts) <= {"OK", "ILL_CONDITIONED", "AMBIGUOUS", "BEYOND_CURVATURE"}


@pytest.mark.data
def test_stored_spline_beyond_the_kink(real_calibration: Calibration) -> None:
    curve = real_calibration.roadway.curve
    points = around(curve, 26_000.0, 26_700.0, 150.0, 8_000, seed=1)
    reason = _check(curve, points, 25_000.0, curve.u_max)
    assert (reason == Invalid.OK).mean() > 0.99


def test_wiggled_circle_is_never_wrong() -> None:
    curve = perturbed(circle_curve(), 2000.0, WIGGLE_FT)
    points = around(curve, 1700.0, 2300.0, 100.0, 8_000, seed=2)
    reason = _check(curve, points, 1000.0, 3000.0)
    assert (reason == Invalid.OK).mean() > 0.7
    assert (reason == Invalid.ILL_CONDITIONED).any()


def test_hairpin_branches_are_told_apart() -> None:
    # 90 ft apart, so the guess grid's 20 ft cells straddle the line halfway between them
    # (the local search alone returned the far branch for ~2 % of these points).
    curve = hairpin(gap=90.0)
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(100.0, 700.0, 10_000), np.full(4, 400.0)])
    y = np.concatenate([rng.uniform(-150.0, 90.0, 10_000), 45.0 + np.array([-0.5, -1e-3,
                                                                           1e-3, 0.5])])
    pos, _, normal = curve.frame(x)
    points = pos + y[:, None] * normal
    cp = curve.closest(points)
    reason = _check(curve, points, curve.u_min, curve.u_max)
    assert (cp.u[(y > 45.01) & (reason == 0)] > 900.0).all()      # the returning branch
    assert (cp.u[(y < 44.99) & (reason == 0)] < 800.0).all()
    assert reason[-4:].tolist() == [Invalid.OK, Invalid.AMBIGUOUS, Invalid.AMBIGUOUS,
                                    Invalid.OK]
    assert (reason[:-4] == Invalid.OK).mean() > 0.999


def test_local_answers_are_certified_on_a_good_road() -> None:
    curve = circle_curve()
    cp = curve.closest(around(curve, 10.0, 3990.0, 80.0, 20_000))
    assert (cp.reason == 0).all()
    assert cp.global_search.mean() < 0.01     # the fast path: no global search


@pytest.mark.data
def test_trusted_range_takes_the_fast_path(real_calibration: Calibration) -> None:
    curve = real_calibration.roadway.curve
    cp = curve.closest(around(curve, 1.0, 21_500.0, 80.0, 50_000))
    assert (cp.reason == 0).all() and cp.global_search.mean() < 0.001
    assert curve.conditioning.certified[:21_500].min() > 150.0

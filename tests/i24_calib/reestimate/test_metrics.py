"""Drift metrics on constructed point sets with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from i24_calib.reestimate.metrics import (
    drift_between,
    fitness,
    full_drift,
    set_error,
    subdrift_i,
    subdrift_ii,
)


def _translation(dx: float, dy: float) -> np.ndarray:
    return np.array([[1.0, 0, dx], [0, 1.0, dy], [0, 0, 1]])


def test_set_error_is_the_mean_distance() -> None:
    pts = np.array([[0.0, 0], [1, 0], [0, 2]])
    assert set_error(lambda p: p, lambda p: p + [3.0, 4.0], pts) == pytest.approx(5.0)
    assert set_error(lambda p: p, lambda p: p * 2, pts) == pytest.approx((0 + 1 + 2) / 3)
    assert np.isnan(set_error(lambda p: p, lambda p: p, np.zeros((0, 2))))


def test_drift_between_translations_and_scalings() -> None:
    img = np.random.default_rng(0).uniform(0, 100, (50, 2))
    st = np.random.default_rng(1).uniform(0, 100, (50, 2))
    d = drift_between(_translation(3, 4), np.eye(3), img, st)
    assert d.ft == pytest.approx(5.0) and d.px == pytest.approx(5.0)
    # state plane scaled 2x about the origin: image px drift of the inverse is half the distance
    s = np.diag([2.0, 2.0, 1.0])
    d = drift_between(s, np.eye(3), img, st)
    assert d.ft == pytest.approx(np.linalg.norm(img, axis=1).mean())
    assert d.px == pytest.approx(0.5 * np.linalg.norm(st, axis=1).mean())


def test_fitness_zero_on_exact_points_and_known_offset() -> None:
    h = np.array([[2.0, 0.1, 5], [0.0, 1.5, -3], [1e-4, 0, 1]])
    img = np.random.default_rng(2).uniform(0, 500, (30, 2))
    mapped = (h @ np.column_stack([img, np.ones(30)]).T).T
    st = mapped[:, :2] / mapped[:, 2:]
    assert fitness(h, img, st).ft == pytest.approx(0.0, abs=1e-9)
    assert fitness(h, img, st).px == pytest.approx(0.0, abs=1e-6)
    assert fitness(h, img, st + [0.0, 2.0]).ft == pytest.approx(2.0)


def test_full_drift_against_a_true_p() -> None:
    h_true = np.array([[0.5, 0.02, 100.0], [0.01, 0.8, 50.0], [1e-5, 2e-4, 1.0]])
    p = np.zeros((3, 4))
    p[:, [0, 1, 3]] = np.linalg.inv(h_true)
    p[:, 2] = [0.0, -5.0, 0.0]
    region = np.random.default_rng(3).uniform(100, 400, (40, 2))
    assert full_drift(h_true, p, region).ft == pytest.approx(0.0, abs=1e-8)
    shifted = _translation(1.0, 0.0) @ h_true  # every point 1 ft east in the state plane
    assert full_drift(shifted, p, region).ft == pytest.approx(1.0)


def test_subdrifts_measure_reference_and_method_against_the_instant() -> None:
    img = np.random.default_rng(4).uniform(0, 500, (20, 2))
    st = np.random.default_rng(5).uniform(0, 500, (20, 2))
    instant = _translation(2.0, 0.0)      # the camera has drifted 2 ft east
    assert subdrift_i(np.eye(3), instant, img, st).ft == pytest.approx(2.0)
    assert subdrift_ii(_translation(1.5, 0.0), instant, img, st).ft == pytest.approx(0.5)
    assert subdrift_ii(instant, instant, img, st).px == pytest.approx(0.0)

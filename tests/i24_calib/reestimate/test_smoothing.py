"""Static and dynamic re-estimation on synthetic series with planted outliers."""

from __future__ import annotations

import numpy as np
import pytest

from i24_calib.reestimate.smoothing import (
    LocalFrame,
    OnlineSmoother,
    SmoothingConfig,
    dynamic_series,
    reject_outliers,
    static_estimate,
)
from i24_msgs_py.errors import I24Error

_NS = 1_000_000_000
# a camera's image -> state plane map: a perspective part, then the offset of the state plane
BASE = (np.array([[1.0, 0, 1_772_000.0], [0, 1.0, 624_600.0], [0, 0, 1]])
        @ np.array([[0.8, 0.3, -200.0], [-0.2, 1.1, -150.0], [1e-4, 8e-4, 1.0]]))
IMG = np.random.default_rng(0).uniform([0, 200], [960, 540], (60, 2))


def _state(h: np.ndarray) -> np.ndarray:
    m = (h @ np.column_stack([IMG, np.ones(len(IMG))]).T).T
    return m[:, :2] / m[:, 2:]


FRAME = LocalFrame.from_points(IMG, _state(BASE))


def _drifted(shift_ft: float) -> np.ndarray:
    """BASE with the state plane moved ``shift_ft`` east (a pure, exactly known drift)."""
    return np.array([[1.0, 0, shift_ft], [0, 1.0, 0], [0, 0, 1]]) @ BASE


def _error_ft(h: np.ndarray, shift_ft: float) -> float:
    return float(np.linalg.norm(_state(h) - _state(_drifted(shift_ft)), axis=1).mean())


def test_outliers_removed_and_static_is_the_inlier_mean() -> None:
    rng = np.random.default_rng(1)
    hs = np.array([_drifted(s) for s in rng.normal(0.0, 0.2, 30)])
    bad = np.array([BASE * np.diag([1, 1, 1]) for _ in range(3)])
    bad[:, 0, 1] *= 1.8  # a component 80 % off: gross failures
    bad[:, 1, 0] *= -6.0
    mixed = np.concatenate([hs, bad])
    keep = reject_outliers(mixed, 0.3, FRAME)
    assert keep[:30].all() and not keep[30:].any()
    assert _error_ft(static_estimate(mixed, 0.3, FRAME), 0.0) < 0.15
    with pytest.raises(I24Error, match="no instantaneous"):
        static_estimate(np.zeros((0, 3, 3)))


def test_raw_components_flip_sign_without_the_local_frame() -> None:
    """Why the local frame: near-equal maps with offsets of 1e6 ft differ wildly in small
    raw components."""
    a, b = _drifted(0.0), _drifted(0.5)
    local = FRAME.to_local(np.array([a, b]))
    rel_local = np.abs(local[0] - local[1]).max() / np.abs(local[0]).max()
    assert rel_local < 0.01
    np.testing.assert_allclose(FRAME.from_local(local)[1], b / b[2, 2], rtol=1e-9)


@pytest.mark.parametrize("degree", [0, 1])
def test_dynamic_recovers_a_smooth_series(degree: int) -> None:
    rng = np.random.default_rng(2)
    t = np.arange(15.0, 1200.0, 30.0)
    truth = 2.0 * np.sin(2 * np.pi * t / 1200.0) + t / 400.0  # ft
    hs = np.array([_drifted(s + rng.normal(0, 0.5)) for s in truth])
    hs[[5, 17]] = hs[[5, 17]] * np.array([[1, 2.0, 1], [1, 1, 1], [1, 1, 1]])  # outliers
    stamps = (t * _NS).astype(np.int64)
    out_t, out_h = dynamic_series(hs, stamps, 0, 1200 * _NS,
                                  SmoothingConfig(degree=degree), FRAME)
    assert out_t[0] == 0 and out_t[-1] == 1200 * _NS
    assert np.all(np.diff(out_t) == 10 * _NS)  # an estimate every 10 s, gaps included
    ts = out_t / _NS
    want = 2.0 * np.sin(2 * np.pi * ts / 1200.0) + ts / 400.0
    err = np.array([_error_ft(h, w) for h, w in zip(out_h, want, strict=True)])
    raw = np.array([_error_ft(h, w) for h, w in zip(hs, truth, strict=True)])
    raw = raw[np.isfinite(raw) & (raw < 50)]  # the planted outliers aside
    assert np.median(err) < 0.6 * np.median(raw)  # smoother than the instants
    assert err.max() < (1.0 if degree == 0 else 0.6)


def test_online_uses_only_the_past() -> None:
    smoother = OnlineSmoother(SmoothingConfig(min_support=2), FRAME)
    assert smoother.current(0.0) is None
    for k, s in enumerate([0.0, 1.0, 2.0, 3.0]):
        smoother.add(30.0 * k, _drifted(s))
    # a steady lean of 1 ft per 30 s: the local line predicts 10 s ahead without lag
    assert _error_ft(smoother.current(100.0), 100.0 / 30.0) < 0.05
    bins = smoother.predict(100 * _NS, 30 * _NS)
    assert [b for b, _ in bins] == [100 * _NS, 110 * _NS, 120 * _NS]
    smoother.add(120.0, BASE * np.array([[1, 3.0, 1], [1, 1, 1], [1, 1, 1]]))  # an outlier
    assert smoother.rejected == 1 and smoother.count == 4


def test_config_validation_names_the_field() -> None:
    with pytest.raises(I24Error, match="degree"):
        SmoothingConfig(degree=2)
    with pytest.raises(I24Error, match="step_s"):
        SmoothingConfig(step_s=0)

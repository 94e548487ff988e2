"""The vectorized Kalman bank equals filterpy's per-track filter (the reference of issue
#19): the same states and covariances, to 1e-9, over random predicts and updates."""

from __future__ import annotations

import numpy as np
import pytest

from i24_track.kalman import STATE_DIM, KalmanBank, KalmanParams

filterpy_kalman = pytest.importorskip("filterpy.kalman")

_STEP_S = 0.1


def _reference(params: KalmanParams, x0: np.ndarray, p0: np.ndarray
               ) -> filterpy_kalman.KalmanFilter:
    kf = filterpy_kalman.KalmanFilter(dim_x=STATE_DIM, dim_z=5)
    kf.x, kf.P = x0.copy(), p0.copy()
    kf.H = np.eye(5, STATE_DIM)
    kf.R = np.diag(params.r)
    return kf


def _predict(kf: filterpy_kalman.KalmanFilter, params: KalmanParams, dt: float) -> None:
    f = np.eye(STATE_DIM)
    f[0, 5] = dt
    kf.predict(F=f, Q=np.diag(params.q) * (dt / _STEP_S))


@pytest.mark.parametrize("seed", range(5))
def test_bank_equals_filterpy_per_track(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = KalmanParams()
    bank = KalmanBank(params)
    n = 40
    meas = np.column_stack([rng.uniform(0, 20_000, n), rng.uniform(-60, 60, n),
                            rng.uniform(10, 70, n), rng.uniform(5, 9, n),
                            rng.uniform(4, 13, n)])
    bank.spawn(meas, rng.uniform(-120, 120, n), rng.integers(0, 7, n))
    refs = [_reference(params, bank.x[k], bank.p[k]) for k in range(n)]
    for _ in range(30):
        which = np.flatnonzero(rng.random(n) < 0.8)          # some tracks coast
        dt = rng.uniform(0.0, 0.5, len(which))               # each its own dt
        bank.predict(dt, which)
        for k, d in zip(which.tolist(), dt.tolist(), strict=True):
            _predict(refs[k], params, d)
        hit = np.flatnonzero(rng.random(n) < 0.6)
        z = bank.x[hit, :5] + rng.normal(0, 2.0, (len(hit), 5))
        bank.update(hit, z)
        for k, zk in zip(hit.tolist(), z, strict=True):
            refs[k].update(zk)
    x = np.array([r.x.ravel() for r in refs])
    p = np.array([r.P for r in refs])
    np.testing.assert_allclose(bank.x, x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(bank.p, p, rtol=1e-9, atol=1e-9 * np.abs(p).max())

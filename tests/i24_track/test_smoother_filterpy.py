"""The vectorized RTS smoother equals filterpy's per-track filter and ``rts_smoother`` (the
reference of issue #19), to 1e-9, on random trajectories with gaps and uneven steps."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from i24_track.kalman import STATE_DIM, KalmanParams
from i24_track.linking.smoother import rts_smooth

filterpy_kalman = pytest.importorskip("filterpy.kalman")

_STEP_S = 0.1


def _reference(params: KalmanParams, t_s: np.ndarray, z: np.ndarray, hit: np.ndarray,
               v0: float) -> tuple[np.ndarray, np.ndarray]:
    """filterpy: one KalmanFilter over the rows (predict every row after the first, update
    the measured ones), then filterpy.kalman.rts_smoother with the same F and Q per step
    (its ``Fs[k]``, ``Qs[k]``: from row k to row k + 1)."""
    kf = filterpy_kalman.KalmanFilter(dim_x=STATE_DIM, dim_z=5)
    kf.x = np.r_[z[0], v0]
    kf.P = np.diag(params.p0)
    kf.H = np.eye(5, STATE_DIM)
    kf.R = np.diag(params.r)
    xs, ps, fs, qs = [kf.x.copy()], [kf.P.copy()], [], []
    for k in range(1, len(t_s)):
        dt = (t_s[k] - t_s[k - 1]) * 1e-9
        f = np.eye(STATE_DIM)
        f[0, 5] = dt
        q = np.diag(params.q) * (dt / _STEP_S)
        kf.predict(F=f, Q=q)
        if hit[k]:
            kf.update(z[k])
        xs.append(kf.x.copy())
        ps.append(kf.P.copy())
        fs.append(f)
        qs.append(q)
    fs.append(np.eye(STATE_DIM))        # after the last row: unused
    qs.append(np.zeros((STATE_DIM, STATE_DIM)))
    x, p, _, _ = filterpy_kalman.rts_smoother(np.array(xs), np.array(ps), fs, qs)
    return x, p


@pytest.mark.parametrize("seed", range(4))
def test_smoother_equals_filterpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = KalmanParams()
    lengths = rng.integers(1, 60, 25)
    starts = np.r_[0, np.cumsum(lengths)]
    n = int(starts[-1])
    steps = rng.choice([100_000_000, 100_000_000, 200_000_000, 50_000_000, 1_300_000_000],
                       n)   # 0.1 s mostly, some uneven, some long gaps
    t_s = np.concatenate([1_700_000_000_000_000_000 + np.cumsum(steps[a:b])
                          for a, b in itertools.pairwise(starts)])
    v0 = rng.uniform(-120, 120, len(lengths))
    truth_x = np.concatenate([rng.uniform(0, 20_000) + v * (t_s[a:b] - t_s[a]) * 1e-9
                              for v, a, b in zip(v0, starts[:-1], starts[1:], strict=True)])
    z = np.column_stack([truth_x, rng.uniform(-60, 60, n), rng.uniform(10, 70, n),
                         rng.uniform(5, 9, n), rng.uniform(4, 13, n)])
    z += rng.normal(0, 1.5, z.shape)
    hit = rng.random(n) < 0.7
    out = rts_smooth(t_s, z, hit, starts, v0, params)
    for j, (a, b) in enumerate(itertools.pairwise(starts)):
        x, p = _reference(params, t_s[a:b], z[a:b], hit[a:b], float(v0[j]))
        np.testing.assert_allclose(out.x[a:b], x, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out.p[a:b], p, rtol=1e-9, atol=1e-9 * np.abs(p).max())


def test_unmeasured_rows_are_the_model_interpolation() -> None:
    """Between two exact measurements of a vehicle at constant speed, the smoothed gap lies
    on the line between them (the CV model's interpolation), speed included."""
    params = KalmanParams(r=(1e-6, 1e-6, 1e-6, 1e-6, 1e-6))
    t_s = np.arange(40, dtype=np.int64) * 100_000_000
    x = 1000.0 + 88.0 * t_s * 1e-9
    z = np.column_stack([x, np.full(40, 6.0), np.full(40, 15.0), np.full(40, 6.0),
                         np.full(40, 5.0)])
    hit = np.ones(40, bool)
    hit[10:30] = False
    out = rts_smooth(t_s, z, hit, np.array([0, 40]), np.array([88.0]), params)
    np.testing.assert_allclose(out.x[10:30, 0], x[10:30], atol=0.05)
    np.testing.assert_allclose(out.x[10:30, 5], 88.0, atol=0.05)
    assert np.all(out.var[10:30, 0] > out.var[9, 0])     # less certain inside the gap

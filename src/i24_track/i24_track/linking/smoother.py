"""A Rauch-Tung-Striebel smoother of the trackers' Kalman model, vectorized over trajectories.

The model is :mod:`i24_track.kalman`'s: state [x, y, l, w, h, v] (ft, ft/s), ``x += v dt``,
the rest random walks, Q = diag(q) dt / 0.1 s, H the first five components, R = diag(r).
Its covariance only couples x with v, so the filter and the smoother split into one 2 x 2
block (x, v) and four scalars (y, l, w, h), each a closed form of the matrix products
(filterpy's ``KalmanFilter`` + ``rts_smoother`` per track are the reference it equals,
``tests/i24_track/test_smoother_filterpy.py``).

Rows are given sorted by trajectory, then by time.  A row is measured or not (a gap that
linking closed, a state the tracker interpolated): an unmeasured row is predicted only, so
after the backward pass it is the model's interpolation between its neighbours.  The loop
runs over the step index within a trajectory (the longest trajectory's length), each step
vectorized over every trajectory still that long.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i24_track.kalman import MEAS_DIM, STATE_DIM, KalmanParams

__all__ = ["SmoothedStates", "rts_smooth"]

_STEP_S = 0.1
_X, _V = 0, 5
_SCALARS = np.array([1, 2, 3, 4])     # y, l, w, h: random walks


@dataclass(frozen=True)
class SmoothedStates:
    """Smoothed states of N rows.

    Attributes:
        x: (N, 6) float64 [x, y, l, w, h, v] (ft, ft/s).
        var: (N, 6) float64 the covariances' diagonals.
        xv: (N,) float64 their only off-diagonal entry P[x, v] (= P[v, x]).
    """

    x: np.ndarray
    var: np.ndarray
    xv: np.ndarray

    @property
    def p(self) -> np.ndarray:
        """(N, 6, 6) the full covariances (a new array)."""
        p = np.zeros((len(self.x), STATE_DIM, STATE_DIM))
        idx = np.arange(STATE_DIM)
        p[:, idx, idx] = self.var
        p[:, _X, _V] = p[:, _V, _X] = self.xv
        return p


def _step_rows(starts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The trajectories by length (longest first), their first rows in that order, and how
    many of them are longer than each step index k."""
    lengths = np.diff(starts)
    order = np.argsort(-lengths, kind="stable")
    active = np.searchsorted(-lengths[order], -np.arange(int(lengths.max(initial=0))),
                             side="left")
    return order, starts[:-1][order], active


def rts_smooth(stamps_ns: np.ndarray, meas: np.ndarray, measured: np.ndarray,
               starts: np.ndarray, speed0: np.ndarray,
               params: KalmanParams | None = None) -> SmoothedStates:
    """Filter forward and smooth backward every trajectory of the rows.

    Args:
        stamps_ns: (N,) int64 row stamps, increasing within each trajectory.
        meas: (N, 5) float64 measurements [x, y, l, w, h] (ft); read where ``measured``,
            and at each trajectory's first row (its initial state).
        measured: (N,) bool whether the row is a measurement.
        starts: (T + 1,) int64 offsets: trajectory t is rows ``starts[t]:starts[t + 1]``.
        speed0: (T,) float64 each trajectory's initial speed (ft/s, signed along x).
        params: the model's noise (default: the trackers' :class:`KalmanParams`).

    Returns:
        The smoothed states, covariance diagonals and x-v covariances of every row.
    """
    params = params or KalmanParams()
    p0, q, r = (np.asarray(v, np.float64) for v in (params.p0, params.q, params.r))
    t_s = np.asarray(stamps_ns, np.int64)
    meas = np.asarray(meas, np.float64)
    measured = np.asarray(measured, bool)
    starts = np.asarray(starts, np.int64)
    n = len(t_s)
    xf, varf, xvf = np.zeros((n, STATE_DIM)), np.zeros((n, STATE_DIM)), np.zeros(n)
    xp, varp, xvp = np.zeros((n, STATE_DIM)), np.zeros((n, STATE_DIM)), np.zeros(n)
    order, first, active = _step_rows(starts)
    if len(active) == 0:
        return SmoothedStates(xf, varf, xvf)
    rows = first[:active[0]]
    xf[rows, :MEAS_DIM] = meas[rows]
    xf[rows, _V] = np.asarray(speed0, np.float64)[order][:active[0]]
    varf[rows] = p0
    xp[rows], varp[rows] = xf[rows], varf[rows]
    for k in range(1, len(active)):
        rows = first[:active[k]] + k
        _forward(rows, t_s, meas, measured, q, r, (xf, varf, xvf), (xp, varp, xvp))
    xs, vars_, xvs = xf.copy(), varf.copy(), xvf.copy()
    for k in range(len(active) - 1, 0, -1):
        rows = first[:active[k]] + k
        _backward(rows, t_s, (xf, varf, xvf), (xp, varp, xvp), (xs, vars_, xvs))
    return SmoothedStates(xs, vars_, xvs)


def _forward(rows: np.ndarray, t_s: np.ndarray, meas: np.ndarray, measured: np.ndarray,
             q: np.ndarray, r: np.ndarray, filt: tuple[np.ndarray, ...],
             pred: tuple[np.ndarray, ...]) -> None:
    """Predict rows from the row before each and update the measured ones."""
    xf, varf, xvf = filt
    xp, varp, xvp = pred
    prev = rows - 1
    dt = (t_s[rows] - t_s[prev]) * 1e-9
    scale = dt / _STEP_S
    x = xf[prev].copy()
    var = varf[prev] + q * scale[:, None]
    a, b, c = varf[prev, _X], xvf[prev], varf[prev, _V]
    x[:, _X] = x[:, _X] + x[:, _V] * dt
    var[:, _X] = a + 2.0 * b * dt + c * dt * dt + q[_X] * scale
    xv = b + c * dt
    xp[rows], varp[rows], xvp[rows] = x, var, xv
    hit = measured[rows]
    if hit.any():
        h = rows[hit]
        x, var, xv = x[hit], var[hit], xv[hit]
        resid = meas[h] - x[:, :MEAS_DIM]
        inv = 1.0 / (var[:, :MEAS_DIM] + r)
        gain = var[:, :MEAS_DIM] * inv
        gain_v = xv * inv[:, _X]
        x[:, :MEAS_DIM] = x[:, :MEAS_DIM] + gain * resid
        x[:, _V] = x[:, _V] + gain_v * resid[:, _X]
        var_v = var[:, _V] - gain_v * xv
        xv = xv * (1.0 - gain[:, _X])
        var[:, :MEAS_DIM] = var[:, :MEAS_DIM] * (1.0 - gain)
        var[:, _V] = var_v
        xf[h], varf[h], xvf[h] = x, var, xv
    coast = rows[~hit]
    xf[coast], varf[coast], xvf[coast] = xp[coast], varp[coast], xvp[coast]


def _backward(rows: np.ndarray, t_s: np.ndarray, filt: tuple[np.ndarray, ...],
              pred: tuple[np.ndarray, ...], smooth: tuple[np.ndarray, ...]) -> None:
    """Smooth each row's predecessor from the row (already smoothed): x_k += C (x_{k+1}^s -
    x_{k+1}^-), P_k += C (P_{k+1}^s - P_{k+1}^-) C^T, C = P_k F^T (P_{k+1}^-)^-1."""
    xf, varf, xvf = filt
    xp, varp, xvp = pred
    xs, vars_, xvs = smooth
    prev = rows - 1
    dt = (t_s[rows] - t_s[prev]) * 1e-9
    # scalars (y, l, w, h): C = p_k / p_{k+1}^-
    gain = varf[prev][:, _SCALARS] / varp[rows][:, _SCALARS]
    d_x = xs[rows][:, _SCALARS] - xp[rows][:, _SCALARS]
    d_p = vars_[rows][:, _SCALARS] - varp[rows][:, _SCALARS]
    xs[prev[:, None], _SCALARS] = xf[prev][:, _SCALARS] + gain * d_x
    vars_[prev[:, None], _SCALARS] = varf[prev][:, _SCALARS] + gain * gain * d_p
    # (x, v): P F^T = [[a + b dt, b], [b + c dt, c]], times the inverse of the prediction's
    a, b, c = varf[prev, _X], xvf[prev], varf[prev, _V]
    pa, pb, pc = varp[rows, _X], xvp[rows], varp[rows, _V]
    det = pa * pc - pb * pb
    m00, m01, m10, m11 = a + b * dt, b, b + c * dt, c
    c00 = (m00 * pc - m01 * pb) / det
    c01 = (m01 * pa - m00 * pb) / det
    c10 = (m10 * pc - m11 * pb) / det
    c11 = (m11 * pa - m10 * pb) / det
    ex, ev = xs[rows, _X] - xp[rows, _X], xs[rows, _V] - xp[rows, _V]
    xs[prev, _X] = xf[prev, _X] + c00 * ex + c01 * ev
    xs[prev, _V] = xf[prev, _V] + c10 * ex + c11 * ev
    da, db, dc = vars_[rows, _X] - pa, xvs[rows] - pb, vars_[rows, _V] - pc
    # C D C^T for symmetric D = [[da, db], [db, dc]]
    t00, t01 = c00 * da + c01 * db, c00 * db + c01 * dc
    t10, t11 = c10 * da + c11 * db, c10 * db + c11 * dc
    vars_[prev, _X] = a + t00 * c00 + t01 * c01
    xvs[prev] = b + t00 * c10 + t01 * c11
    vars_[prev, _V] = c + t10 * c10 + t11 * c11

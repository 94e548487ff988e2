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


def _step_major(starts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows in step-major order: trajectories by length (longest first), then step k
    of every trajectory longer than k, one after the other.  Returns that order (M,) of
    row numbers, the trajectory order (T,) and the offsets (K + 1,) of each step's block:
    block k's trajectories are the first ``off[k + 1] - off[k]`` of block k - 1's, so a
    step and its predecessors are two slices."""
    lengths = np.diff(starts)
    order = np.argsort(-lengths, kind="stable")
    active = np.searchsorted(-lengths[order], -np.arange(int(lengths.max(initial=0))),
                             side="left")
    first = starts[:-1][order]
    step = np.repeat(np.arange(len(active)), active)
    within = np.arange(len(step)) - np.repeat(np.cumsum(active) - active, active)
    return first[within] + step, order, np.r_[0, np.cumsum(active)]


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
    perm, order, off = _step_major(np.asarray(starts, np.int64))
    t_s = np.asarray(stamps_ns, np.int64)[perm]
    z = np.asarray(meas, np.float64)[perm]
    hit = np.asarray(measured, bool)[perm]
    n = len(perm)
    xf, varf, xvf = np.zeros((n, STATE_DIM)), np.zeros((n, STATE_DIM)), np.zeros(n)
    xp, varp, xvp = np.zeros((n, STATE_DIM)), np.zeros((n, STATE_DIM)), np.zeros(n)
    if n:
        born = slice(0, off[1])
        xf[born, :MEAS_DIM] = z[born]
        xf[born, _V] = np.asarray(speed0, np.float64)[order][:off[1]]
        varf[born] = p0
        xp[born], varp[born] = xf[born], varf[born]
    for k in range(1, len(off) - 1):
        cur, prev = slice(off[k], off[k + 1]), slice(off[k - 1], off[k - 1] + off[k + 1]
                                                     - off[k])
        _forward(cur, prev, t_s, z, hit, q, r, (xf, varf, xvf), (xp, varp, xvp))
    xs, vars_, xvs = xf.copy(), varf.copy(), xvf.copy()
    for k in range(len(off) - 2, 0, -1):
        cur, prev = slice(off[k], off[k + 1]), slice(off[k - 1], off[k - 1] + off[k + 1]
                                                     - off[k])
        _backward(cur, prev, t_s, (xf, varf, xvf), (xp, varp, xvp), (xs, vars_, xvs))
    out = [np.empty_like(a) for a in (xs, vars_, xvs)]
    for dst, src in zip(out, (xs, vars_, xvs), strict=True):
        dst[perm] = src
    return SmoothedStates(*out)


def _forward(cur: slice, prev: slice, t_s: np.ndarray, meas: np.ndarray,
             measured: np.ndarray, q: np.ndarray, r: np.ndarray,
             filt: tuple[np.ndarray, ...], pred: tuple[np.ndarray, ...]) -> None:
    """Predict the rows ``cur`` from their predecessors ``prev`` and update the measured
    ones."""
    xf, varf, xvf = filt
    xp, varp, xvp = pred
    dt = (t_s[cur] - t_s[prev]) * 1e-9
    scale = dt / _STEP_S
    a, b, c = varf[prev, _X], xvf[prev], varf[prev, _V]
    x, var = xp[cur], varp[cur]        # views: the prediction is written in place
    x[:] = xf[prev]
    x[:, _X] += x[:, _V] * dt
    var[:] = varf[prev] + q * scale[:, None]
    var[:, _X] = a + 2.0 * b * dt + c * dt * dt + q[_X] * scale
    xvp[cur] = b + c * dt
    xf[cur], varf[cur], xvf[cur] = x, var, xvp[cur]
    hit = np.flatnonzero(measured[cur])
    if not len(hit):
        return
    h = hit + cur.start
    x, var, xv = x[hit], var[hit], xvp[h]
    resid = meas[h] - x[:, :MEAS_DIM]
    inv = 1.0 / (var[:, :MEAS_DIM] + r)
    gain = var[:, :MEAS_DIM] * inv
    gain_v = xv * inv[:, _X]
    x[:, :MEAS_DIM] += gain * resid
    x[:, _V] += gain_v * resid[:, _X]
    var[:, _V] -= gain_v * xv
    var[:, :MEAS_DIM] *= 1.0 - gain
    xf[h], varf[h], xvf[h] = x, var, xv * (1.0 - gain[:, _X])


def _backward(cur: slice, prev: slice, t_s: np.ndarray, filt: tuple[np.ndarray, ...],
              pred: tuple[np.ndarray, ...], smooth: tuple[np.ndarray, ...]) -> None:
    """Smooth the predecessors ``prev`` of the rows ``cur`` (already smoothed): x_k += C
    (x_{k+1}^s - x_{k+1}^-), P_k += C (P_{k+1}^s - P_{k+1}^-) C^T, C = P_k F^T
    (P_{k+1}^-)^-1."""
    xf, varf, xvf = filt
    xp, varp, xvp = pred
    xs, vars_, xvs = smooth
    dt = (t_s[cur] - t_s[prev]) * 1e-9
    # scalars (y, l, w, h): C = p_k / p_{k+1}^-
    sc = slice(1, 5)
    gain = varf[prev, sc] / varp[cur, sc]
    xs[prev, sc] = xf[prev, sc] + gain * (xs[cur, sc] - xp[cur, sc])
    vars_[prev, sc] = varf[prev, sc] + gain * gain * (vars_[cur, sc] - varp[cur, sc])
    # (x, v): P F^T = [[a + b dt, b], [b + c dt, c]], times the inverse of the prediction's
    a, b, c = varf[prev, _X], xvf[prev], varf[prev, _V]
    pa, pb, pc = varp[cur, _X], xvp[cur], varp[cur, _V]
    det = pa * pc - pb * pb
    m00, m10 = a + b * dt, b + c * dt
    c00 = (m00 * pc - b * pb) / det
    c01 = (b * pa - m00 * pb) / det
    c10 = (m10 * pc - c * pb) / det
    c11 = (c * pa - m10 * pb) / det
    ex, ev = xs[cur, _X] - xp[cur, _X], xs[cur, _V] - xp[cur, _V]
    xs[prev, _X] = xf[prev, _X] + c00 * ex + c01 * ev
    xs[prev, _V] = xf[prev, _V] + c10 * ex + c11 * ev
    da, db, dc = vars_[cur, _X] - pa, xvs[cur] - pb, vars_[cur, _V] - pc
    # C D C^T for symmetric D = [[da, db], [db, dc]]
    t00, t01 = c00 * da + c01 * db, c00 * db + c01 * dc
    t10, t11 = c10 * da + c11 * db, c10 * db + c11 * dc
    vars_[prev, _X] = a + t00 * c00 + t01 * c01
    xvs[prev] = b + t00 * c10 + t01 * c11
    vars_[prev, _V] = c + t10 * c10 + t11 * c11

"""A vectorized Kalman filter for roadway tracks, state [x, y, l, w, h, v] (ft, ft/s).

Constant velocity along x (``x += v dt``), everything else a random walk.  All tracks are
predicted and updated at once (filterpy filters one track per object, a Python loop per box;
at ~1,000 live tracks that loop dominates).  The default noise is the I-24 authors' fitted
filter (``kalman_filter_params/kf_params_save4.json``: initial P, per-step Q of class 0, R),
with Q scaled by dt / 0.1 s.

A new track's size starts from its class's fitted mean size (``class_size`` of the same
file) fused with the first box: the prior has variance ``p0`` and the box ``r``, so a
sedan's first length is ``(p0_l * l_box + r_l * 14.99) / (p0_l + r_l)`` (83 % box, 17 %
prior; width 62 % box, height 40 %), and the variance ``p0 r / (p0 + r)``.

With diagonal ``p0``, ``q`` and ``r`` the covariance only ever couples x with v, so it is
kept as its diagonal (N, 6) and that pair (N, 2), and predict / update are closed forms of
the matrix products ``F P F^T + Q`` and ``P - K H P`` (tens of array operations instead of
two 6 x 6 products per track).  Each of their multiply-adds is fused (one rounding, as the
FMA kernels of the BLAS that computed the matrix form round), so the states equal the
matrix form's to the bit, on any machine.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from i24_msgs_py.classes import MEAN_SIZE_FT, NUM_CLASSES

__all__ = ["KalmanBank", "KalmanFilter", "KalmanParams", "class_size_table", "fused_multiply_add"]

STATE_DIM, MEAS_DIM = 6, 5
_STEP_S = 0.1
_SIZE = slice(2, 5)   # l, w, h in the state and the measurement
_X, _V = 0, 5         # the coupled pair of the state
_DEFAULT_SIZES = tuple(MEAN_SIZE_FT[c] for c in sorted(MEAN_SIZE_FT))
#: Veltkamp's splitter for binary64 (2^27 + 1): a = hi + lo with 26-bit halves.
_SPLITTER = 134217729.0


def _two_product(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p, e) with p = fl(a b) and p + e = a b exactly (Dekker; no overflow)."""
    p = a * b
    t = _SPLITTER * a
    a_hi = t - (t - a)
    a_lo = a - a_hi
    t = _SPLITTER * b
    b_hi = t - (t - b)
    b_lo = b - b_hi
    return p, ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo


def _two_sum(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, e) with s = fl(a + b) and s + e = a + b exactly (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def fused_multiply_add(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``a * b + c`` rounded once (float64 arrays of one shape), like the FMA instruction.

    Boldo & Melquiond's emulation (IEEE Trans. Computers 57(4), 2008): the exact product
    and sum are split into error-free pairs and their tail rounded to odd, so the final
    rounding to nearest is the correct one.  Valid away from overflow and underflow.
    """
    uh, ul = _two_product(a, b)
    th, tl = _two_sum(c, uh)
    s, e = _two_sum(tl, ul)
    even = (s.view(np.int64) & 1) == 0
    odd = np.where((e != 0) & even, np.nextafter(s, np.copysign(np.inf, e)), s)
    return th + odd


def _diag(values: tuple[float, ...]) -> np.ndarray:
    return np.diag(np.asarray(values, dtype=np.float64))


@dataclass(frozen=True)
class KalmanParams:
    """Noise of the filter (diagonals).

    Attributes:
        p0: initial state variance [x, y, l, w, h, v] (for l, w, h: the spread of a
            class's sizes about its mean).  q: process noise per 0.1 s.
        r: measurement noise [x, y, l, w, h].  mean_speed: initial |v| (ft/s).
        class_sizes: mean (l, w, h) ft per class id (``VehicleClass`` order); empty: a new
            track takes its first box's size as is.
    """

    p0: tuple[float, ...] = (25.0, 3.5, 202.934921, 6.200263, 17.942835, 100000.0)
    q: tuple[float, ...] = (1.0e-4, 0.5, 0.01, 0.01, 0.01, 16.0)
    r: tuple[float, ...] = (25.0, 3.5, 40.458229, 3.798145, 26.782757)
    mean_speed: float = 109.220497
    class_sizes: tuple[tuple[float, float, float], ...] = _DEFAULT_SIZES

    def __post_init__(self) -> None:
        if len(self.p0) != STATE_DIM or len(self.q) != STATE_DIM or len(self.r) != MEAS_DIM:
            raise ValueError("KalmanParams: p0 and q need 6 values, r needs 5")
        if min(self.p0) <= 0 or min(self.r) <= 0 or min(self.q) < 0:
            raise ValueError("KalmanParams: variances must be positive")
        if self.class_sizes and (len(self.class_sizes) != NUM_CLASSES
                                 or any(len(s) != 3 or min(s) <= 0 for s in self.class_sizes)):
            raise ValueError(f"KalmanParams: class_sizes needs {NUM_CLASSES} positive "
                             "(l, w, h) triples")

    def with_class_sizes(self, sizes: Mapping[int, Sequence[float]] | None
                         ) -> KalmanParams:
        """A copy whose size priors are ``sizes`` (class id -> (l, w, h) ft, e.g. a
        calibration's ``class_sizes`` fitted by the I-24 authors); a class it lacks keeps
        :data:`~i24_msgs_py.classes.MEAN_SIZE_FT`.  ``None``: this one."""
        if sizes is None:
            return self
        return replace(self, class_sizes=class_size_table(sizes))


def class_size_table(sizes: Mapping[int, Sequence[float]]
                     ) -> tuple[tuple[float, float, float], ...]:
    """:attr:`KalmanParams.class_sizes` from a mapping class id -> (l, w, h) ft (missing
    classes: :data:`~i24_msgs_py.classes.MEAN_SIZE_FT`); an unknown class id is an error."""
    unknown = sorted(int(k) for k in sizes if not 0 <= int(k) < NUM_CLASSES)
    if unknown:
        raise ValueError(f"class_sizes: unknown class id(s) {unknown}")
    table = {int(k): tuple(float(v) for v in size) for k, size in sizes.items()}
    out = []
    for c in sorted(MEAN_SIZE_FT):
        size = table.get(int(c), MEAN_SIZE_FT[c])
        if len(size) != 3:
            raise ValueError(f"class_sizes: class {int(c)} needs (l, w, h), got {size}")
        out.append((float(size[0]), float(size[1]), float(size[2])))
    return tuple(out)


class KalmanFilter:
    """The filter's arithmetic on arrays its caller holds (a tracker's table columns).

    A track set is three arrays of N rows: ``x`` (N, 6) states [x, y, l, w, h, v],
    ``var`` (N, 6) the covariances' diagonals and ``xv`` (N, 2) their only off-diagonal
    entries [P[x, v], P[v, x]]; :meth:`predict` and :meth:`update` change them in place.
    """

    def __init__(self, params: KalmanParams | None = None) -> None:
        self.params = params or KalmanParams()
        self._p0 = np.asarray(self.params.p0, np.float64)
        self._q = np.asarray(self.params.q, np.float64)
        self._r = np.asarray(self.params.r, np.float64)
        self._sizes = np.asarray(self.params.class_sizes, np.float64).reshape(-1, 3)

    def initial(self, meas: np.ndarray, speed: np.ndarray, classes: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, var, xv) of new tracks from measurements (K, 5), prior speeds (K,) ft/s and,
        with ``classes`` (K,) and ``params.class_sizes``, the class size prior."""
        x = np.column_stack([meas, speed]).astype(np.float64)
        var = np.broadcast_to(self._p0, (len(meas), STATE_DIM)).copy()
        if classes is not None and len(self._sizes) and len(meas):
            prior = self._sizes[np.asarray(classes, np.int64)]
            p0, r = self._p0[_SIZE], self._r[_SIZE]
            x[:, _SIZE] = (p0 * meas[:, _SIZE] + r * prior) / (p0 + r)
            var[:, _SIZE] = p0 * r / (p0 + r)
        return x, var, np.zeros((len(meas), 2))

    def predict(self, x_all: np.ndarray, var_all: np.ndarray, xv_all: np.ndarray,
                dt: np.ndarray, index: np.ndarray | None = None) -> None:
        """Advance rows ``index`` (default: all) by their own dt (seconds, >= 0), in place:
        ``x += v dt``, ``P = F P F^T + Q dt / 0.1 s``."""
        sel = slice(None) if index is None else np.asarray(index, np.int64)
        x, var, xv = x_all[sel], var_all[sel], xv_all[sel]
        dt = np.broadcast_to(np.asarray(dt, dtype=np.float64).reshape(-1), (len(x),))
        x[:, _X] = x[:, _X] + dt * x[:, _V]
        p_xx, p_vv, p_xv, p_vx = var[:, _X], var[:, _V], xv[:, 0], xv[:, 1]
        # (F P)[x, x], (F P)[x, v] = (F P F^T)[x, v], (F P F^T)[v, x]
        first = fused_multiply_add(np.stack([dt, dt, p_vv]), np.stack([p_vx, p_vv, dt]),
                                   np.stack([p_xx, p_xv, p_vx]))
        fp_xx, fp_xv = first[0], first[1]
        var[:, _X] = fused_multiply_add(fp_xv, dt, fp_xx)
        var += self._q * (dt / _STEP_S)[:, None]
        xv[:, 0], xv[:, 1] = fp_xv, first[2]
        x_all[sel], var_all[sel], xv_all[sel] = x, var, xv

    def update(self, x_all: np.ndarray, var_all: np.ndarray, xv_all: np.ndarray,
               index: np.ndarray, meas: np.ndarray) -> None:
        """Fuse measurements (K, 5) [x, y, l, w, h] into rows ``index`` (K,) (distinct), in
        place: ``K = P H^T S^-1`` with S = H P H^T + R diagonal."""
        if len(index) == 0:
            return
        x, var, xv = x_all[index], var_all[index], xv_all[index]
        inv = 1.0 / (var[:, :MEAS_DIM] + self._r)
        gain = var[:, :MEAS_DIM] * inv                 # K[j, j], j < 5
        gain_vx = xv[:, 1] * inv[:, _X]                # K[v, x]
        resid = meas - x[:, :MEAS_DIM]
        x[:, :MEAS_DIM] = x[:, :MEAS_DIM] + gain * resid
        x[:, _V] = x[:, _V] + gain_vx * resid[:, _X]
        var_v = var[:, _V] - gain_vx * xv[:, 0]
        xv = np.column_stack([xv[:, 0] - gain[:, _X] * xv[:, 0],
                              xv[:, 1] - gain_vx * var[:, _X]])
        var[:, :MEAS_DIM] = var[:, :MEAS_DIM] - gain * var[:, :MEAS_DIM]
        var[:, _V] = var_v
        x_all[index], var_all[index], xv_all[index] = x, var, xv


class KalmanBank:
    """States (N, 6) and covariances of N tracks (a mutable working set of its own; the
    trackers keep theirs as columns of their track table and use :class:`KalmanFilter`).

    Attributes:
        x: (N, 6) float64 states [x, y, l, w, h, v].
        var: (N, 6) float64 the covariances' diagonals.
        xv: (N, 2) float64 their only off-diagonal entries, [P[x, v], P[v, x]].
    """

    def __init__(self, params: KalmanParams | None = None) -> None:
        self.filter = KalmanFilter(params)
        self.params = self.filter.params
        self.x = np.zeros((0, STATE_DIM))
        self.var = np.zeros((0, STATE_DIM))
        self.xv = np.zeros((0, 2))

    def __len__(self) -> int:
        return len(self.x)

    @property
    def p(self) -> np.ndarray:
        """(N, 6, 6) the full covariances (a new array)."""
        p = np.zeros((len(self.x), STATE_DIM, STATE_DIM))
        idx = np.arange(STATE_DIM)
        p[:, idx, idx] = self.var
        p[:, _X, _V], p[:, _V, _X] = self.xv[:, 0], self.xv[:, 1]
        return p

    def spawn(self, meas: np.ndarray, speed: np.ndarray, classes: np.ndarray | None = None
              ) -> None:
        """Append tracks (:meth:`KalmanFilter.initial`)."""
        x, var, xv = self.filter.initial(meas, speed, classes)
        self.x = np.concatenate([self.x, x])
        self.var = np.concatenate([self.var, var])
        self.xv = np.concatenate([self.xv, xv])

    def keep(self, mask: np.ndarray) -> None:
        """Drop the tracks where ``mask`` is False."""
        self.x, self.var, self.xv = self.x[mask], self.var[mask], self.xv[mask]

    def predict(self, dt: np.ndarray, index: np.ndarray | None = None) -> None:
        """Advance tracks ``index`` (default: all) by their dt (:meth:`KalmanFilter.predict`)."""
        self.filter.predict(self.x, self.var, self.xv, dt, index)

    def update(self, index: np.ndarray, meas: np.ndarray) -> None:
        """Fuse measurements (K, 5) into tracks ``index`` (:meth:`KalmanFilter.update`)."""
        self.filter.update(self.x, self.var, self.xv, index, meas)

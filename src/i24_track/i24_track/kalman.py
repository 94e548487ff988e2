"""A vectorized Kalman filter for roadway tracks, state [x, y, l, w, h, v] (ft, ft/s).

Constant velocity along x (``x += v dt``), everything else a random walk.  All tracks are
predicted and updated at once with batched matrix products (filterpy filters one track per
object, a Python loop per box; at ~1,000 live tracks that loop dominates).  The default
noise is the I-24 authors' fitted filter (``kalman_filter_params/kf_params_save4.json``:
initial P, per-step Q of class 0, R), with Q scaled by dt / 0.1 s.

A new track's size starts from its class's fitted mean size (``class_size`` of the same
file) fused with the first box: the prior has variance ``p0`` and the box ``r``, so a
sedan's first length is ``(p0_l * l_box + r_l * 14.99) / (p0_l + r_l)`` (83 % box, 17 %
prior; width 62 % box, height 40 %), and the variance ``p0 r / (p0 + r)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i24_msgs_py.classes import MEAN_SIZE_FT, NUM_CLASSES

__all__ = ["KalmanBank", "KalmanParams"]

STATE_DIM, MEAS_DIM = 6, 5
_STEP_S = 0.1
_SIZE = slice(2, 5)   # l, w, h in the state and the measurement
_DEFAULT_SIZES = tuple(MEAN_SIZE_FT[c] for c in sorted(MEAN_SIZE_FT))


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


@dataclass
class KalmanBank:
    """States (N, 6) and covariances (N, 6, 6) of N tracks (a mutable working set)."""

    params: KalmanParams = field(default_factory=KalmanParams)
    x: np.ndarray = field(default_factory=lambda: np.zeros((0, STATE_DIM)))
    p: np.ndarray = field(default_factory=lambda: np.zeros((0, STATE_DIM, STATE_DIM)))

    def __len__(self) -> int:
        return len(self.x)

    def spawn(self, meas: np.ndarray, speed: np.ndarray, classes: np.ndarray | None = None
              ) -> None:
        """Append tracks initialized from measurements (K, 5), prior speeds (K,) ft/s and,
        with ``classes`` (K,) and ``params.class_sizes``, the class size prior."""
        x = np.column_stack([meas, speed]).astype(np.float64)
        p = np.broadcast_to(_diag(self.params.p0), (len(meas), STATE_DIM, STATE_DIM)).copy()
        if classes is not None and self.params.class_sizes and len(meas):
            prior = np.asarray(self.params.class_sizes)[np.asarray(classes, np.int64)]
            p0 = np.asarray(self.params.p0)[_SIZE]
            r = np.asarray(self.params.r)[_SIZE]
            x[:, _SIZE] = (p0 * meas[:, _SIZE] + r * prior) / (p0 + r)
            idx = np.arange(2, 5)
            p[:, idx, idx] = p0 * r / (p0 + r)
        self.x = np.concatenate([self.x, x])
        self.p = np.concatenate([self.p, p])

    def keep(self, mask: np.ndarray) -> None:
        """Drop the tracks where ``mask`` is False."""
        self.x, self.p = self.x[mask], self.p[mask]

    def predict(self, dt: np.ndarray, index: np.ndarray | None = None) -> None:
        """Advance tracks ``index`` (default: all) by their own dt (seconds, >= 0)."""
        sel = slice(None) if index is None else np.asarray(index, np.int64)
        x, p = self.x[sel], self.p[sel]
        dt = np.broadcast_to(np.asarray(dt, dtype=np.float64).reshape(-1), (len(x),))
        f = np.broadcast_to(np.eye(STATE_DIM), (len(dt), STATE_DIM, STATE_DIM)).copy()
        f[:, 0, 5] = dt
        q = _diag(self.params.q)[None] * (dt / _STEP_S)[:, None, None]
        self.x[sel] = np.einsum("nij,nj->ni", f, x)
        self.p[sel] = f @ p @ f.transpose(0, 2, 1) + q

    def update(self, index: np.ndarray, meas: np.ndarray) -> None:
        """Fuse measurements (K, 5) [x, y, l, w, h] into tracks ``index`` (K,)."""
        if len(index) == 0:
            return
        p = self.p[index]
        s = p[:, :MEAS_DIM, :MEAS_DIM] + _diag(self.params.r)[None]
        k = p[:, :, :MEAS_DIM] @ np.linalg.inv(s)
        resid = meas - self.x[index, :MEAS_DIM]
        self.x[index] = self.x[index] + np.einsum("nij,nj->ni", k, resid)
        self.p[index] = p - k @ p[:, :MEAS_DIM, :]

"""A vectorized Kalman filter for roadway tracks, state [x, y, l, w, h, v] (ft, ft/s).

Constant velocity along x (``x += v dt``), everything else a random walk.  All tracks are
predicted and updated at once with batched matrix products (filterpy filters one track per
object, a Python loop per box; at ~1,000 live tracks that loop dominates).  The default
noise is the I-24 authors' fitted filter (``kalman_filter_params/kf_params_save4.json``:
initial P, per-step Q of class 0, R), with Q scaled by dt / 0.1 s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["KalmanBank", "KalmanParams"]

STATE_DIM, MEAS_DIM = 6, 5
_STEP_S = 0.1


def _diag(values: tuple[float, ...]) -> np.ndarray:
    return np.diag(np.asarray(values, dtype=np.float64))


@dataclass(frozen=True)
class KalmanParams:
    """Noise of the filter (diagonals).

    Attributes:
        p0: initial state variance [x, y, l, w, h, v].  q: process noise per 0.1 s.
        r: measurement noise [x, y, l, w, h].  mean_speed: initial |v| (ft/s).
    """

    p0: tuple[float, ...] = (25.0, 3.5, 202.934921, 6.200263, 17.942835, 100000.0)
    q: tuple[float, ...] = (1.0e-4, 0.5, 0.01, 0.01, 0.01, 16.0)
    r: tuple[float, ...] = (25.0, 3.5, 40.458229, 3.798145, 26.782757)
    mean_speed: float = 109.220497

    def __post_init__(self) -> None:
        if len(self.p0) != STATE_DIM or len(self.q) != STATE_DIM or len(self.r) != MEAS_DIM:
            raise ValueError("KalmanParams: p0 and q need 6 values, r needs 5")
        if min(self.p0) <= 0 or min(self.r) <= 0 or min(self.q) < 0:
            raise ValueError("KalmanParams: variances must be positive")


@dataclass
class KalmanBank:
    """States (N, 6) and covariances (N, 6, 6) of N tracks (a mutable working set)."""

    params: KalmanParams = field(default_factory=KalmanParams)
    x: np.ndarray = field(default_factory=lambda: np.zeros((0, STATE_DIM)))
    p: np.ndarray = field(default_factory=lambda: np.zeros((0, STATE_DIM, STATE_DIM)))

    def __len__(self) -> int:
        return len(self.x)

    def spawn(self, meas: np.ndarray, direction: np.ndarray) -> None:
        """Append tracks initialized from measurements (K, 5) moving in ``direction``."""
        x = np.column_stack([meas, direction * self.params.mean_speed])
        p = np.broadcast_to(_diag(self.params.p0), (len(meas), STATE_DIM, STATE_DIM))
        self.x = np.concatenate([self.x, x])
        self.p = np.concatenate([self.p, p])

    def keep(self, mask: np.ndarray) -> None:
        """Drop the tracks where ``mask`` is False."""
        self.x, self.p = self.x[mask], self.p[mask]

    def predict(self, dt: np.ndarray) -> None:
        """Advance every track by its own dt (N,) seconds (>= 0)."""
        dt = np.asarray(dt, dtype=np.float64).reshape(-1)
        f = np.broadcast_to(np.eye(STATE_DIM), (len(dt), STATE_DIM, STATE_DIM)).copy()
        f[:, 0, 5] = dt
        self.x = np.einsum("nij,nj->ni", f, self.x)
        q = _diag(self.params.q)[None] * (dt / _STEP_S)[:, None, None]
        self.p = f @ self.p @ f.transpose(0, 2, 1) + q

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

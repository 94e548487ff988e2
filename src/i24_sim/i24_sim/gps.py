"""GPS truth of the instrumented vehicles, with the seed's artifacts: ~1 s dropouts during
which the receiver repeats its last fix (a sawtooth in x(t)), and a small constant bias."""

from __future__ import annotations

import numpy as np

from i24_sim.scenario import GpsConfig
from i24_sim.traffic import Trajectories

__all__ = ["GpsLogger", "gps_positions", "instrumented_vehicles"]


def instrumented_vehicles(traj: Trajectories, cfg: GpsConfig, seed: int) -> np.ndarray:
    """Sorted ids of the vehicles that carry a GPS logger."""
    rng = np.random.default_rng([seed, 11])
    ids = np.unique(traj.vid)
    return np.sort(ids[rng.random(len(ids)) < cfg.instrumented_fraction])


def gps_positions(traj: Trajectories, rows: np.ndarray, cfg: GpsConfig, fps: float,
                  seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) ft reported by GPS for the trajectory ``rows`` (sorted by frame per vehicle)."""
    vid, frame = traj.vid[rows], traj.frame[rows]
    x, y = traj.x[rows].copy(), traj.y[rows].copy()
    rng = np.random.default_rng([seed, 13])
    for v in np.unique(vid):
        sel = np.flatnonzero(vid == v)
        sel = sel[np.argsort(frame[sel])]
        bias = rng.normal(0.0, cfg.bias_ft, 2)
        x[sel] += bias[0]
        y[sel] += bias[1]
        n = len(sel)
        starts = np.flatnonzero(rng.random(n) < cfg.dropout_rate_per_s / fps)
        hold = int(round(cfg.dropout_s * fps))
        for s in starts:
            x[sel[s:s + hold]] = x[sel[s]]
            y[sel[s:s + hold]] = y[sel[s]]
    return x, y


class GpsLogger:
    """:func:`instrumented_vehicles` and :func:`gps_positions` for a run streamed in blocks
    (memory of one block plus a few numbers per instrumented vehicle).

    Whether a vehicle carries a logger, its bias, and its dropouts are drawn from generators
    keyed by (seed, vehicle), so they do not depend on the block length; a dropout that
    runs past a block's end continues into the next.
    """

    def __init__(self, cfg: GpsConfig, fps: float, seed: int) -> None:
        self.cfg, self.fps, self.seed = cfg, fps, seed
        self._carries: dict[int, bool] = {}
        self._rng: dict[int, np.random.Generator] = {}
        self._bias: dict[int, np.ndarray] = {}
        self._hold: dict[int, tuple[int, float, float]] = {}   # frames left, held x, y

    def carries(self, vids: np.ndarray) -> np.ndarray:
        """(N,) bool: which of the vehicle numbers ``vids`` carry a logger."""
        uniq, inverse = np.unique(np.asarray(vids, np.int64), return_inverse=True)
        for v in uniq.tolist():
            if v not in self._carries:
                rng = np.random.default_rng([self.seed, 11, v])
                self._carries[v] = bool(rng.random() < self.cfg.instrumented_fraction)
        return np.array([self._carries[v] for v in uniq.tolist()], bool)[inverse]

    @property
    def instrumented(self) -> np.ndarray:
        """Sorted numbers of the instrumented vehicles seen so far."""
        return np.array(sorted(v for v, c in self._carries.items() if c), np.int64)

    def positions(self, traj: Trajectories, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) ft the loggers report for the block's ``rows`` (instrumented vehicles'
        rows, sorted by frame); blocks must come in order."""
        vid, frame = traj.vid[rows], traj.frame[rows]
        x, y = traj.x[rows].copy(), traj.y[rows].copy()
        hold_frames = int(round(self.cfg.dropout_s * self.fps))
        for v in np.unique(vid).tolist():
            sel = np.flatnonzero(vid == v)
            sel = sel[np.argsort(frame[sel], kind="stable")]
            if v not in self._rng:
                self._rng[v] = np.random.default_rng([self.seed, 13, v])
                self._bias[v] = self._rng[v].normal(0.0, self.cfg.bias_ft, 2)
            x[sel] += self._bias[v][0]
            y[sel] += self._bias[v][1]
            starts = self._rng[v].random(len(sel)) < self.cfg.dropout_rate_per_s / self.fps
            left, hx, hy = self._hold.get(v, (0, 0.0, 0.0))
            for i in range(len(sel)):   # per instrumented row: a few dozen vehicles a block
                if left > 0:
                    x[sel[i]], y[sel[i]] = hx, hy
                    left -= 1
                elif starts[i]:
                    left, hx, hy = hold_frames - 1, x[sel[i]], y[sel[i]]
            self._hold[v] = (left, hx, hy)
        return x, y

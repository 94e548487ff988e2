"""GPS truth of the instrumented vehicles, with the seed's artifacts: ~1 s dropouts during
which the receiver repeats its last fix (a sawtooth in x(t)), and a small constant bias."""

from __future__ import annotations

import numpy as np

from i24_sim.scenario import GpsConfig
from i24_sim.traffic import Trajectories

__all__ = ["gps_positions", "instrumented_vehicles"]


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

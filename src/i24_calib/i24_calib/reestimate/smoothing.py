"""From instantaneous estimates to a homography series (seed App. 2.3-2.4, and a causal
variant for streaming).

* static (2.3): estimates with any component more than ``max_rel_dev`` (30 %) off the
  component mean are rejected iteratively (worst first), then the component mean;
* dynamic (2.4): the same rejection, then at every ``step_s`` (10 s) a Gaussian-weighted
  component mean, its window widened until ``min_support`` estimates lie within it
  (``degree: 0``, the seed's); ``degree: 1`` (default) fits a Gaussian-weighted line per
  component instead (local linear), which has no bias at the ends of the data and follows a
  steady lean without lag;
* online: the dynamic rule using only estimates from the past, for the streaming graph.

Homographies are compared and averaged component-wise in a :class:`LocalFrame`: pixels and
state plane feet centred on the side's labels and scaled by their spread, ``h[2, 2] = 1``.
There every component is O(1) (raw image -> state plane matrices, with offsets of 10^6 ft,
flip the sign of small components between nearly equal maps).  A component's deviation is
relative to ``max(|mean|, floor * largest |mean|)`` so that components near zero do not
reject everything.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i24_msgs_py.errors import ConfigError, I24Error
from i24_msgs_py.settings import check_settings, setting

__all__ = ["LocalFrame", "OnlineSmoother", "SmoothingConfig", "dynamic_series", "kernel_estimate",
           "reject_outliers", "static_estimate"]

_NS = 1_000_000_000


@dataclass(frozen=True)
class SmoothingConfig:
    """Attributes:
        max_rel_dev: outlier limit per component, relative to the mean (0.3 = 30 %).
        step_s: spacing of dynamic estimates.  window_s: smallest Gaussian window half-width.
        max_window_s: the widest it grows to.  min_support: estimates a window must hold.
        degree: 0 = Gaussian-weighted mean (App. 2.4), 1 = Gaussian-weighted local line.
    """

    max_rel_dev: float = setting(0.3, gt=0)
    step_s: float = setting(10.0, gt=0)
    window_s: float = setting(60.0, gt=0)
    max_window_s: float = setting(600.0, gt=0)
    min_support: int = setting(4, ge=1)
    degree: int = setting(1, ge=0, le=1)

    def __post_init__(self) -> None:
        check_settings(self, "smoothing")
        if self.max_window_s < self.window_s:
            raise ConfigError(f"smoothing.max_window_s: must be >= window_s ({self.window_s}), "
                              f"got {self.max_window_s}")


_FLOOR = 0.05


def _normalized(hs: np.ndarray) -> np.ndarray:
    hs = np.asarray(hs, np.float64).reshape(-1, 3, 3)
    return hs / hs[:, 2:3, 2:3]


@dataclass(frozen=True, eq=False)
class LocalFrame:
    """Similarity transforms that centre and scale pixels (``t_img``) and state plane feet
    (``t_sp``), both (3, 3): local H = t_sp @ H @ inv(t_img)."""

    t_img: np.ndarray
    t_sp: np.ndarray

    @classmethod
    def from_points(cls, image_pts: np.ndarray, state_pts: np.ndarray) -> LocalFrame:
        def similarity(pts: np.ndarray) -> np.ndarray:
            pts = np.asarray(pts, np.float64).reshape(-1, 2)
            c, s = pts.mean(axis=0), max(float(pts.std(axis=0).mean()), 1e-9)
            return np.array([[1 / s, 0, -c[0] / s], [0, 1 / s, -c[1] / s], [0, 0, 1]])

        return cls(similarity(image_pts), similarity(state_pts))

    @classmethod
    def identity(cls) -> LocalFrame:
        return cls(np.eye(3), np.eye(3))

    def to_local(self, hs: np.ndarray) -> np.ndarray:
        return _normalized(self.t_sp @ np.asarray(hs).reshape(-1, 3, 3)
                           @ np.linalg.inv(self.t_img))

    def from_local(self, hs: np.ndarray) -> np.ndarray:
        return _normalized(np.linalg.inv(self.t_sp) @ np.asarray(hs).reshape(-1, 3, 3)
                           @ self.t_img)


def _relative_deviation(flat: np.ndarray, mean: np.ndarray) -> np.ndarray:
    scale = np.maximum(np.abs(mean), _FLOOR * np.abs(mean).max())
    return np.abs(flat - mean) / scale


def reject_outliers(hs: np.ndarray, max_rel_dev: float = 0.3,
                    frame: LocalFrame | None = None) -> np.ndarray:
    """(M,) bool inliers of (M, 3, 3) homographies: while any estimate has a component more
    than ``max_rel_dev`` off the inliers' mean, drop the worst one (App. 2.3)."""
    flat = (frame or LocalFrame.identity()).to_local(hs).reshape(-1, 9)
    keep = np.ones(len(flat), bool)
    while keep.sum() > 2:
        dev = _relative_deviation(flat, flat[keep].mean(axis=0))
        worst = np.where(keep, dev.max(axis=1), -1.0)
        i = int(np.argmax(worst))
        if worst[i] <= max_rel_dev:
            break
        keep[i] = False
    return keep


def static_estimate(hs: np.ndarray, max_rel_dev: float = 0.3,
                    frame: LocalFrame | None = None) -> np.ndarray:
    """(3, 3) component mean of the inliers (App. 2.3)."""
    frame = frame or LocalFrame.identity()
    if len(np.asarray(hs).reshape(-1, 9)) == 0:
        raise I24Error("static estimate: no instantaneous estimates")
    local = frame.to_local(hs)
    return frame.from_local(local[reject_outliers(hs, max_rel_dev, frame)].mean(axis=0))[0]


def kernel_estimate(hs: np.ndarray, times_s: np.ndarray, t: float, config: SmoothingConfig
                    ) -> np.ndarray | None:
    """Gaussian-weighted component mean (or local line, ``degree: 1``) at ``t`` of estimates
    at ``times_s``; the half-width doubles from ``window_s`` until ``min_support`` estimates
    lie within it (sigma = half of it).  None when even ``max_window_s`` holds too few."""
    w = config.window_s
    while True:
        near = np.abs(times_s - t) <= w
        if near.sum() >= config.min_support:
            break
        if w >= config.max_window_s:
            return None
        w = min(2 * w, config.max_window_s)
    dt = times_s[near] - t
    weights = np.exp(-0.5 * (dt / (w / 2)) ** 2)
    weights = weights / weights.sum()
    mean = np.tensordot(weights, hs[near], axes=1)
    if config.degree == 0 or np.ptp(dt) <= 0:
        return mean
    # weighted least squares of h = a + b * dt per component; the estimate at t is a
    dt_bar = weights @ dt
    var = weights @ (dt - dt_bar) ** 2
    slope = np.tensordot(weights * (dt - dt_bar), hs[near], axes=1) / var
    return mean - slope * dt_bar


def dynamic_series(hs: np.ndarray, stamps_ns: np.ndarray, start_ns: int, end_ns: int,
                   config: SmoothingConfig | None = None, frame: LocalFrame | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """App. 2.4: ``(stamps (T,) ns, homographies (T, 3, 3))`` every ``step_s`` over
    [start, end], also where no instant exists; times with too little support are left out."""
    config = config or SmoothingConfig()
    frame = frame or LocalFrame.identity()
    keep = reject_outliers(hs, config.max_rel_dev, frame)
    hs, times = frame.to_local(hs)[keep], (np.asarray(stamps_ns)[keep] - start_ns) / _NS
    step = int(config.step_s * _NS)
    out_t, out_h = [], []
    for stamp in range(start_ns, end_ns + 1, step):
        h = kernel_estimate(hs, times, (stamp - start_ns) / _NS, config)
        if h is not None:
            out_t.append(stamp)
            out_h.append(h)
    out = frame.from_local(np.array(out_h)) if out_h else np.zeros((0, 3, 3))
    return np.array(out_t, np.int64), out


@dataclass
class OnlineSmoother:
    """Causal smoothing for one camera-side: :meth:`add` each new instant (in time order) and
    get the homography to use from then on, from past estimates only.

    A new estimate is checked against the mean of the inliers so far (the static rule) once
    ``min_support`` are in; an outlier is dropped and counted."""

    config: SmoothingConfig = field(default_factory=SmoothingConfig)
    frame: LocalFrame = field(default_factory=LocalFrame.identity)
    rejected: int = 0
    _times: list[float] = field(default_factory=list)
    _hs: list[np.ndarray] = field(default_factory=list)

    def add(self, stamp_s: float, h: np.ndarray) -> np.ndarray | None:
        """Add the estimate of the instant ``stamp_s``; return the smoothed homography there
        (None until one estimate is in)."""
        h = self.frame.to_local(h)[0]
        if len(self._hs) >= self.config.min_support:
            dev = _relative_deviation(h.ravel(), np.mean(self._hs, axis=0).ravel())
            if dev.max() > self.config.max_rel_dev:
                self.rejected += 1
                return self.current(stamp_s)
        self._times.append(stamp_s)
        self._hs.append(h)
        return self.current(stamp_s)

    def current(self, stamp_s: float) -> np.ndarray | None:
        if not self._hs:
            return None
        times, hs = np.array(self._times), np.array(self._hs)
        cfg = self.config
        support = min(cfg.min_support, len(hs))
        local = kernel_estimate(hs, times, stamp_s, SmoothingConfig(
            cfg.max_rel_dev, cfg.step_s, cfg.window_s, max(cfg.max_window_s, 1e12), support,
            cfg.degree))
        return None if local is None else self.frame.from_local(local)[0]

    def predict(self, from_ns: int, horizon_ns: int) -> list[tuple[int, np.ndarray]]:
        """``(bin start ns, H)`` for each ``step_s`` bin of [from, from + horizon), each H the
        estimate at its bin's middle from the estimates added so far."""
        step = int(self.config.step_s * _NS)
        out = []
        for start in range(from_ns, from_ns + max(horizon_ns, 1), step):
            h = self.current((start + step / 2) / _NS)
            if h is not None:
                out.append((start, h))
        return out

    @property
    def count(self) -> int:
        return len(self._hs)

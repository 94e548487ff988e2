"""Time-space diagrams of a whole corridor hour, rasterized as they stream (seed Fig. 15/16).

The seed plots every one of the hour's 123,768,540 detections as a pixel of roadway x
against time, one diagram per direction (1 px = 2 ft x 0.16 s).  :class:`TimeSpaceRaster`
accumulates points into a fixed grid per direction as they come (counts and a summed value,
e.g. speed), so a diagram of 10^8 points costs one image of memory and one ``imshow``;
stop-and-go waves show as bands of low speed running upstream.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from i24_msgs_py.errors import ConfigError

__all__ = ["TimeSpaceRaster"]

_DIRECTIONS = ((-1, "westbound (WB)"), (1, "eastbound (EB)"))
#: The speed colour scale's top (ft/s; 88 ft/s = 60 mph).
_SPEED_MAX_FT_S = 100.0
#: Points gathered before they are binned.
_BUFFER_POINTS = 4_000_000


@dataclass
class TimeSpaceRaster:
    """Counts (and summed values) of points per (x bin, time bin) and direction.

    Attributes:
        t0_ns: time of the first column.  duration_s: time span covered (later points are
        dropped).  x_range: (lo, hi) ft.  dt_s, dx_ft: bin sizes.
    """

    t0_ns: int
    duration_s: float
    x_range: tuple[float, float]
    dt_s: float = 2.0
    dx_ft: float = 20.0
    _counts: dict[int, np.ndarray] = field(init=False, repr=False)
    _sums: dict[int, np.ndarray] = field(init=False, repr=False)
    _buffer: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = field(
        init=False, repr=False, default_factory=list)
    _buffered: int = field(init=False, repr=False, default=0)

    def __post_init__(self) -> None:
        if not (self.duration_s > 0 and self.dt_s > 0 and self.dx_ft > 0
                and self.x_range[1] > self.x_range[0]):
            raise ConfigError("TimeSpaceRaster: needs duration_s, dt_s, dx_ft > 0 and "
                              "x_range lo < hi")
        shape = (int(np.ceil((self.x_range[1] - self.x_range[0]) / self.dx_ft)),
                 int(np.ceil(self.duration_s / self.dt_s)))
        self._counts = {d: np.zeros(shape, np.int64) for d, _ in _DIRECTIONS}
        self._sums = {d: np.zeros(shape) for d, _ in _DIRECTIONS}

    def add(self, stamps_ns: np.ndarray, x: np.ndarray, direction: np.ndarray,
            value: np.ndarray | None = None) -> None:
        """Points (each (N,)): stamps ns, roadway x ft, direction +-1, optional value
        (buffered: binned a few million points at a time)."""
        t = (np.asarray(stamps_ns, np.int64) - self.t0_ns) / 1e9
        x = np.asarray(x, np.float64)
        col = np.floor(t / self.dt_s).astype(np.int64)
        row = np.floor((x - self.x_range[0]) / self.dx_ft).astype(np.int64)
        shape = self._counts[1].shape
        ok = ((t >= 0) & (t < self.duration_s) & (x >= self.x_range[0]) & (x < self.x_range[1])
              & (col < shape[1]) & (row < shape[0]))
        flat = np.where(ok, row * shape[1] + col, -1)
        values = None if value is None else np.asarray(value, np.float64)
        self._buffer.append((flat, np.asarray(direction), values))
        self._buffered += len(flat)
        if self._buffered >= _BUFFER_POINTS:
            self._flush()

    def _flush(self) -> None:
        if not self._buffer:
            return
        flat = np.concatenate([b[0] for b in self._buffer])
        d = np.concatenate([b[1] for b in self._buffer])
        has_value = all(b[2] is not None for b in self._buffer)
        values = np.concatenate([b[2] for b in self._buffer]) if has_value else None
        self._buffer, self._buffered = [], 0
        shape = self._counts[1].shape
        size = shape[0] * shape[1]
        for sign, _ in _DIRECTIONS:
            sel = (flat >= 0) & (d == sign)
            self._counts[sign] += np.bincount(flat[sel], minlength=size).reshape(shape)
            if values is not None:
                self._sums[sign] += np.bincount(flat[sel], values[sel], size).reshape(shape)

    @property
    def counts(self) -> dict[int, np.ndarray]:
        """Per direction (+1 EB, -1 WB): (x bins, time bins) point counts."""
        self._flush()
        return self._counts

    @property
    def sums(self) -> dict[int, np.ndarray]:
        """Per direction: (x bins, time bins) summed values."""
        self._flush()
        return self._sums

    @property
    def total(self) -> int:
        return int(sum(c.sum() for c in self.counts.values()))

    def save_png(self, path: str | Path, title: str, colour: str = "count") -> Path:
        """Both directions side by side: ``colour`` "count" (points per bin, log scale) or
        "value" (mean value per bin, e.g. speed ft/s; empty bins white)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.colors import LogNorm

        path = Path(path)
        fig, axes = plt.subplots(1, 2, figsize=(16, 7), sharey=True)
        extent = (0.0, self.duration_s / 60.0, self.x_range[0], self.x_range[1])
        for ax, (sign, name) in zip(axes, _DIRECTIONS, strict=True):
            counts = self.counts[sign]
            if colour == "value":
                with np.errstate(invalid="ignore", divide="ignore"):
                    image = np.where(counts > 0, np.abs(self.sums[sign]) / counts, np.nan)
                shown = ax.imshow(image, origin="lower", aspect="auto", extent=extent,
                                  cmap="RdYlGn", vmin=0, vmax=_SPEED_MAX_FT_S,
                                  interpolation="nearest")
                label = "mean speed (ft/s)"
            else:
                image = np.where(counts > 0, counts, np.nan)
                shown = ax.imshow(image, origin="lower", aspect="auto", extent=extent,
                                  cmap="viridis", norm=LogNorm(vmin=1,
                                                               vmax=max(counts.max(), 2)),
                                  interpolation="nearest")
                label = "points per bin"
            ax.set_title(f"{name}: {int(counts.sum()):,} points")
            ax.set_xlabel("time (min)")
            fig.colorbar(shown, ax=ax, label=label)
        axes[0].set_ylabel("roadway x (ft)")
        fig.suptitle(f"{title} ({self.dx_ft:g} ft x {self.dt_s:g} s bins)")
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

"""Errors of the (track, truth) pairs matched per step at IoU >= a threshold (Hungarian on
1 - IoU; truth clipped to the x range, every tracker state a candidate), accumulated chunk
after chunk: the x, y and speed errors behind ``i24-eval``'s trajectory figures."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i24_msgs_py.errors import ConfigError
from i24_track.assignment import sparse_assignment
from i24_track.metrics.roadway import FIELDS, RoadwayChunk

__all__ = ["ERROR_FIELDS", "ErrorAccumulator", "TrajectoryErrors"]

#: The TracksArray fields the errors read.
ERROR_FIELDS = (*FIELDS, "speed")
_NS = 1e9


@dataclass(frozen=True)
class TrajectoryErrors:
    """Mean absolute errors of matched (track, truth) pairs: x, y (ft), speed (ft/s)."""

    pairs: int
    x: float
    y: float
    speed: float


class ErrorAccumulator:
    """Matched pairs' errors over the chunks of one sequence (an instance per sequence).

    Args:
        per_vehicle: keep the rows per truth id (32 B per matched pair) for plots.
    """

    def __init__(self, threshold: float, per_vehicle: bool = True) -> None:
        self.threshold = float(threshold)
        self.per_vehicle = per_vehicle
        self._sums, self._count = np.zeros(3), 0
        self._t0: int | None = None
        self._ids: list[np.ndarray] = []
        self._rows: list[np.ndarray] = []

    def add(self, chunk: RoadwayChunk) -> None:
        """One chunk, built with every tracker state (``clip_tracker=False``) and the fields
        :data:`ERROR_FIELDS`."""
        if chunk.tracker_clipped:
            raise ConfigError("trajectory errors take every tracker state: clip_tracker=False")
        if self._t0 is None and len(chunk.stamps_ns):
            self._t0 = int(chunk.stamps_ns[0])
        gt, tr = chunk.gt, chunk.tracker
        ok = chunk.iou >= self.threshold
        i, j, cost = chunk.rows[ok], chunk.cols[ok], 1.0 - chunk.iou[ok]
        lone = (np.bincount(i, minlength=len(gt["x"]))[i] == 1) & \
            (np.bincount(j, minlength=len(tr["x"]))[j] == 1)
        gi, tj = [i[lone]], [j[lone]]
        if not lone.all():     # the contested components, each solved as in its step
            ui, ci = np.unique(i[~lone], return_inverse=True)
            uj, cj = np.unique(j[~lone], return_inverse=True)
            r, c = sparse_assignment(ci, cj, cost[~lone], len(ui), len(uj))
            gi.append(ui[r])
            tj.append(uj[c])
        g, t = np.concatenate(gi), np.concatenate(tj)
        step = np.searchsorted(chunk.gt_offsets, g, side="right") - 1
        order = np.argsort(step, kind="stable")        # per step, as one step's assignment
        g, t, step = g[order], t[order], step[order]
        part = np.column_stack([(chunk.stamps_ns[step] - self._t0) / _NS,
                                tr["x"][t] - gt["x"][g], tr["y"][t] - gt["y"][g],
                                tr["speed"][t] - gt["speed"][g]])
        self._sums += np.abs(part[:, 1:]).sum(axis=0)
        self._count += len(part)
        if self.per_vehicle:
            self._ids.append(gt["ids"][g])
            self._rows.append(part)

    def result(self) -> tuple[TrajectoryErrors, dict[int, np.ndarray]]:
        """The means and, per truth id (in order of its first match), its (K, 4) rows
        ``[t_s, dx, dy, dv]`` (empty without ``per_vehicle``)."""
        means = self._sums / self._count if self._count else np.full(3, np.nan)
        errors = TrajectoryErrors(self._count, *map(float, means))
        if not self._ids:
            return errors, {}
        every, data = np.concatenate(self._ids), np.concatenate(self._rows)
        uniq, first, inverse = np.unique(every, return_index=True, return_inverse=True)
        order = np.argsort(inverse, kind="stable")
        groups = np.split(data[order], np.cumsum(np.bincount(inverse))[:-1])
        return errors, {int(uniq[k]): groups[k] for k in np.argsort(first).tolist()}

"""Trajectories: the states a tracker recorded per id, resampled for output and evaluation.

The seed evaluates tracks interpolated at 0.1 s; :func:`to_frames` places every trajectory
on the given stamps, linearly interpolating across its gaps (never extrapolating), and drops
trajectories shorter than ``min_length`` recorded states.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from i24_msgs_py.arrays import TracksArray, TrackStatus

__all__ = ["Trajectory", "to_frames"]


@dataclass
class Trajectory:
    """One track: id, class, direction and its state [x, y, l, w, h, v] at each recorded
    stamp (the stamps where a box was matched to it, birth included)."""

    id: int
    cls: int = 0
    direction: int = 1
    stamps: list[int] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)
    confidence: float = 0.0

    def __len__(self) -> int:
        return len(self.stamps)


def to_frames(trajectories: Sequence[Trajectory], stamps: Sequence[int] | None = None,
              min_length: int = 1, interpolate: bool = True) -> list[TracksArray]:
    """One TracksArray per stamp (default: every recorded stamp), gaps interpolated."""
    rows: dict[int, list[tuple[int, np.ndarray, int, int, float, int]]] = defaultdict(list)
    grid = None if stamps is None else np.asarray(sorted(stamps), np.int64)
    for traj in trajectories:
        if len(traj) < min_length:
            continue
        t = np.asarray(traj.stamps, np.int64)
        s = np.asarray(traj.states, np.float64)
        if interpolate and grid is not None:
            inside = grid[(grid >= t[0]) & (grid <= t[-1])]
            s = np.column_stack([np.interp(inside, t, s[:, k]) for k in range(s.shape[1])])
            status = np.where(np.isin(inside, t), TrackStatus.CONFIRMED, TrackStatus.LOST)
            t = inside
        else:
            status = np.full(len(t), TrackStatus.CONFIRMED)
        for stamp, state, st in zip(t, s, status, strict=True):
            rows[int(stamp)].append((traj.id, state, traj.direction, traj.cls,
                                     traj.confidence, int(st)))
    keys = sorted(rows) if grid is None else [int(g) for g in grid]
    out = []
    for stamp in keys:
        entries = rows.get(stamp, [])
        if not entries:
            out.append(TracksArray(stamp_ns=stamp))
            continue
        ids, states, direction, cls, conf, status = zip(*entries, strict=True)
        x = np.array(states)
        out.append(TracksArray(
            stamp_ns=stamp, ids=np.array(ids, np.uint64), x=x[:, 0], y=x[:, 1],
            length=x[:, 2], width=x[:, 3], height=x[:, 4], speed=x[:, 5],
            direction=np.array(direction), classes=np.array(cls),
            confidences=np.array(conf), status=np.array(status)))
    return out

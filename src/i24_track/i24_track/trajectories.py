"""Trajectories: the states a tracker recorded per id, resampled for output and evaluation.

A tracker appends each step's records to a :class:`TrajectoryLog` as arrays (no Python work
per track and step) and groups them into :class:`Trajectory` objects once, at the end.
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

__all__ = ["Trajectory", "TrajectoryLog", "to_frames"]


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


class TrajectoryLog:
    """Every recorded state of every track segment, kept as the per-step arrays it came in.

    A segment is one track from its birth to its end (:meth:`open`, :meth:`close`); a
    segment that ends kept (a confirmed track) contributes its records to the trajectory of
    its id, one that ends dropped (a tentative track) contributes nothing.  Kept segments
    of the same id (a vehicle the Oracle sees return) form one trajectory.
    """

    def __init__(self) -> None:
        self._ids = np.zeros(0, np.int64)        # per segment: its track id
        self._direction = np.zeros(0, np.int8)   # per segment: its direction of travel
        self._kept = np.zeros(0, bool)           # per segment: ended kept (or still open)
        self._open = np.zeros(0, bool)           # per segment: not ended yet
        self._chunks: list[tuple[np.ndarray, ...]] = []

    @property
    def segment_ids(self) -> np.ndarray:
        """(S,) track id of each segment."""
        return self._ids

    @property
    def segment_direction(self) -> np.ndarray:
        """(S,) direction of travel of each segment."""
        return self._direction

    @property
    def segment_open(self) -> np.ndarray:
        """(S,) whether each segment is still open."""
        return self._open

    @property
    def segment_kept(self) -> np.ndarray:
        """(S,) whether each segment ended kept (or is still open)."""
        return self._kept

    def __len__(self) -> int:
        """Records appended so far."""
        return sum(len(c[0]) for c in self._chunks)

    def open(self, ids: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """(N,) numbers of new segments for track ``ids`` (N,) travelling ``direction``."""
        first = len(self._ids)
        self._ids = np.concatenate([self._ids, np.asarray(ids, np.int64)])
        self._direction = np.concatenate([self._direction, np.asarray(direction, np.int8)])
        self._kept = np.concatenate([self._kept, np.ones(len(ids), bool)])
        self._open = np.concatenate([self._open, np.ones(len(ids), bool)])
        return np.arange(first, len(self._ids), dtype=np.int64)

    def append(self, segments: np.ndarray, stamps_ns: np.ndarray, states: np.ndarray,
               classes: np.ndarray, confidences: np.ndarray) -> None:
        """Records of ``segments`` (N,): stamps (N,) ns, states (N, 6) [x, y, l, w, h, v]
        (copied), classes (N,), confidences (N,)."""
        if len(segments):
            self._chunks.append((np.asarray(segments, np.int64),
                                 np.asarray(stamps_ns, np.int64),
                                 np.array(states, np.float64), np.asarray(classes),
                                 np.asarray(confidences, np.float64)))

    def close(self, segments: np.ndarray, kept: np.ndarray) -> None:
        """End ``segments`` (N,), each kept or dropped as ``kept`` (N,) bool says."""
        self._kept[np.asarray(segments, np.int64)] = np.asarray(kept, bool)
        self._open[np.asarray(segments, np.int64)] = False

    def take(self) -> tuple[np.ndarray, ...]:
        """The records appended since the last call, concatenated: (segments, stamps,
        states, classes, confidences); the log forgets them (a streaming writer's)."""
        chunks, self._chunks = self._chunks, []
        if not chunks:
            return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 6)),
                    np.zeros(0, np.uint8), np.zeros(0))
        return tuple(np.concatenate(c) for c in zip(*chunks, strict=True))

    def trajectories(self, min_length: int = 1) -> list[Trajectory]:
        """The kept segments' records grouped by id, in time order, by id; trajectories of
        fewer than ``min_length`` records are left out.  Class and confidence are the last
        record's, the direction the first segment's."""
        if not self._chunks:
            return []
        seg, stamps, states, cls, conf = (np.concatenate(c) for c in zip(*self._chunks,
                                                                          strict=True))
        keep = self._kept[seg]
        seg, stamps, states, cls, conf = seg[keep], stamps[keep], states[keep], cls[keep], \
            conf[keep]
        ids = self._ids[seg]
        order = np.lexsort((stamps, ids))     # by id, then stamp; stable for equal stamps
        seg, stamps, states, cls, conf, ids = (a[order] for a in
                                               (seg, stamps, states, cls, conf, ids))
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        ends = np.r_[starts[1:], len(ids)]
        out = []
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            if b - a >= min_length:
                out.append(Trajectory(int(ids[a]), int(cls[b - 1]),
                                      int(self._direction[seg[a]]), stamps[a:b].tolist(),
                                      list(states[a:b]), float(conf[b - 1])))
        return out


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

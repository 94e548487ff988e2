"""A tracker's output frames made while it runs, in bounded memory (the offline path at
instrument scale).

:func:`~i24_track.trajectories.to_frames` needs every trajectory whole: the hour's states
(~40 M) in memory.  :class:`FrameStream` instead drains the tracker's
:class:`~i24_track.trajectories.TrajectoryLog` as it goes and writes a frame (one
``TracksArray`` per step stamp, gaps interpolated, never extrapolated) as soon as nothing
can change it any more: every stamp before

* the first record of every open segment not yet confirmed (it may still be dropped, or be
  kept with its records from birth on),
* the last record of every open confirmed segment (a later record would interpolate the
  gap after it),
* with ``rejoin_s`` > 0 (a tracker that gives an id back, as the Oracle does when a vehicle
  returns: its trajectory is interpolated across the gap), the last record of every segment
  closed less than ``rejoin_s`` ago.

The frames equal :func:`~i24_track.trajectories.to_frames` of the finished trajectories,
with two exceptions: a row's class and confidence are those of the latest record when it
was written (not the trajectory's last), and segments of one id more than ``rejoin_s``
apart are not joined across their gap.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from i24_msgs_py.arrays import TracksArray, TrackStatus
from i24_msgs_py.errors import ConfigError
from i24_track.state_table import frames_from_table
from i24_track.trajectories import TrajectoryLog

__all__ = ["DRAIN_EVERY_STEPS", "REJOIN_S", "FrameStream"]

#: Steps between two drains of the log.
DRAIN_EVERY_STEPS = 100
#: How long a closed segment's id may come back and join it (s).
REJOIN_S = 60.0
_NS = 1_000_000_000
_RECORD_FIELDS = ("seg", "stamp", "states", "cls", "conf")


class FrameStream:
    """Frames of one tracker's log, written while it runs.

    Call :meth:`step` after every ``tracker.update`` with the step's stamp and the ids it
    reported (the confirmed tracks); it returns the frames that became final (in time
    order); :meth:`finish` returns the rest.
    """

    def __init__(self, log: TrajectoryLog, min_length: int = 1, rejoin_s: float = 0.0,
                 drain_every: int = DRAIN_EVERY_STEPS) -> None:
        if rejoin_s < 0 or drain_every < 1 or min_length < 1:
            raise ConfigError("FrameStream: rejoin_s must be >= 0, drain_every and "
                              "min_length >= 1")
        self.log = log
        self.min_length = min_length
        self.rejoin_ns = int(rejoin_s * _NS)
        self.drain_every = drain_every
        self._grid: list[int] = []                      # step stamps not written yet
        self._confirmed: set[int] = set()
        self._pending = {k: v[:0] for k, v in zip(_RECORD_FIELDS, log.take(), strict=True)}
        self._first = np.zeros(0, np.int64)             # per segment: first record stamp
        self._last = np.zeros(0, np.int64)              # per segment: last record stamp
        self._count = np.zeros(0, np.int64)             # per segment: records
        self._closed_ns = np.zeros(0, np.int64)         # per segment: when seen closed (-1)
        self._direction: dict[int, int] = {}            # per id: its first segment's
        self._steps = 0

    def step(self, stamp_ns: int, confirmed_ids: Iterable[int]) -> list[TracksArray]:
        """Register one step; the frames that are final now (often none)."""
        self._grid.append(int(stamp_ns))
        self._confirmed.update(int(i) for i in confirmed_ids)
        self._steps += 1
        if self._steps % self.drain_every:
            return []
        return self._drain(int(stamp_ns), final=False)

    def finish(self) -> list[TracksArray]:
        """Every frame not written yet (call after the tracker's ``finish``, which ends
        every segment)."""
        now = self._grid[-1] if self._grid else 0
        return self._drain(now, final=True)

    # -- internals ---------------------------------------------------------------------
    def _absorb(self, now: int) -> None:
        """Take the log's new records; update the per-segment bookkeeping."""
        new = dict(zip(_RECORD_FIELDS, self.log.take(), strict=True))
        self._pending = {k: np.concatenate([self._pending[k], new[k]]) for k in _RECORD_FIELDS}
        grow = len(self.log.segment_ids) - len(self._first)
        big = np.iinfo(np.int64).max
        self._first = np.concatenate([self._first, np.full(grow, big)])
        self._last = np.concatenate([self._last, np.full(grow, -big)])
        self._count = np.concatenate([self._count, np.zeros(grow, np.int64)])
        self._closed_ns = np.concatenate([self._closed_ns, np.full(grow, -1)])
        np.minimum.at(self._first, new["seg"], new["stamp"])
        np.maximum.at(self._last, new["seg"], new["stamp"])
        np.add.at(self._count, new["seg"], 1)
        self._closed_ns[~self.log.segment_open & (self._closed_ns < 0)] = now
        ids = self.log.segment_ids
        for seg in np.unique(new["seg"]).tolist():
            self._direction.setdefault(int(ids[seg]), int(self.log.segment_direction[seg]))

    def _segment_states(self, now: int, final: bool) -> tuple[np.ndarray, np.ndarray]:
        """Per segment: whether its records are final (to be written) and whether they
        wait (may still be dropped or joined); the others' records are dropped."""
        log = self.log
        ids, is_open, kept = log.segment_ids, log.segment_open, log.segment_kept
        uniq, inverse = np.unique(ids, return_inverse=True)
        long_enough = (np.bincount(inverse, self._count, len(uniq))
                       >= self.min_length)[inverse]
        if final:
            return kept & long_enough, np.zeros(len(ids), bool)
        confirmed = np.isin(ids, np.fromiter(self._confirmed, np.int64, len(self._confirmed)))
        recent = self._recently_closed(now)
        usable = kept & long_enough & (confirmed | ~is_open)
        wait = ~usable & kept & (is_open | recent)
        return usable, wait

    def _recently_closed(self, now: int) -> np.ndarray:
        """Per segment: closed less than ``rejoin_s`` ago (its id may still come back)."""
        return ~self.log.segment_open & (now - self._closed_ns < self.rejoin_ns)

    def _horizon(self, now: int, usable: np.ndarray, wait: np.ndarray) -> int:
        """The newest stamp whose frame nothing can change any more (inclusive)."""
        seen = self._count > 0
        is_open = self.log.segment_open
        recent = self._recently_closed(now)
        limits = np.concatenate([self._first[wait & seen] - 1,
                                 self._last[usable & (is_open | recent) & seen], [now - 1]])
        return int(limits.min())

    def _drain(self, now: int, final: bool) -> list[TracksArray]:
        self._absorb(now)
        usable, wait = self._segment_states(now, final)
        horizon = np.iinfo(np.int64).max if final else self._horizon(now, usable, wait)
        p = self._pending
        use, hold = usable[p["seg"]], wait[p["seg"]]
        grid = np.asarray(self._grid, np.int64)
        out_grid = grid[grid <= horizon]
        rows, anchors = self._rows(self.log.segment_ids[p["seg"][use]],
                                   {k: v[use] for k, v in p.items()}, out_grid, horizon)
        keep = hold.copy()
        keep[np.flatnonzero(use)[anchors]] = True
        self._pending = {k: v[keep] for k, v in p.items()}
        self._grid = grid[grid > horizon].tolist()
        return frames_from_table(rows.pop("stamp_ns"), rows, at=out_grid)

    def _rows(self, ids: np.ndarray, rec: dict[str, np.ndarray], grid: np.ndarray,
              horizon: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """Rows at the ``grid`` stamps from the records of final segments (grouped by id,
        interpolated between records as ``np.interp`` does, vectorized over ids), and which
        records to keep as next drain's anchors (each id's records from its last one at or
        before ``horizon`` on)."""
        order = np.lexsort((rec["stamp"], ids))
        ids, t = ids[order], rec["stamp"][order]
        states = rec["states"][order]
        n = len(ids)
        if n == 0:
            return _columns(None), np.zeros(0, bool)
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        ends = np.r_[starts[1:], n]
        group = np.repeat(np.arange(len(starts)), ends - starts)
        # a key increasing over (group, stamp): searches stay inside their group
        t0 = int(t.min())
        span = int(t.max()) - t0 + 1
        key = group * span + (t - t0)
        last = np.searchsorted(key, np.arange(len(starts)) * span
                               + (min(horizon, int(t.max())) - t0), side="right") - 1
        last = np.maximum(last, starts)                       # each id's newest final record
        anchors = np.zeros(n, bool)
        anchors[np.flatnonzero(np.arange(n) >= last[group])] = True
        lo = np.searchsorted(grid, t[starts], side="left")
        hi = np.searchsorted(grid, t[ends - 1], side="right")
        counts = np.maximum(hi - lo, 0)
        row_group = np.repeat(np.arange(len(starts)), counts)
        g = grid[lo[row_group] + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts,
                                                                     counts)]
        j = np.searchsorted(key, row_group * span + (g - t0), side="right") - 1
        j1 = np.minimum(j + 1, ends[row_group] - 1)
        values = _interp(g.astype(np.float64), t.astype(np.float64), states, j, j1,
                         ends[row_group] - 1)
        status = np.where(t[j] == g, TrackStatus.CONFIRMED, TrackStatus.LOST)
        vid = ids[starts]
        direction = np.array([self._direction[int(v)] for v in vid.tolist()], np.int8)
        pick = order[last]
        cols = (vid[row_group], g, values, status, direction[row_group],
                rec["cls"][pick][row_group], rec["conf"][pick][row_group])
        back = np.empty(n, bool)
        back[order] = anchors
        return _columns(cols), back


def _interp(x: np.ndarray, xp: np.ndarray, fp: np.ndarray, j: np.ndarray, j1: np.ndarray,
            end: np.ndarray) -> np.ndarray:
    """``np.interp`` of each column of ``fp`` (R, 6) at ``x`` (M,), where ``j`` is each x's
    last record at or before it and ``j1`` the next (``end``: its group's last record),
    with np.interp's rules: the right end and exact hits take the record's value."""
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (fp[j1] - fp[j]) / (xp[j1] - xp[j])[:, None]
        out = slope * (x - xp[j])[:, None] + fp[j]
    exact = (x == xp[j]) | (j1 == j)
    out[exact] = fp[j][exact]
    at_end = x >= xp[end]
    out[at_end] = fp[end][at_end]
    return out


def _columns(cols: tuple[np.ndarray, ...] | None) -> dict[str, np.ndarray]:
    """The TracksArray columns (and ``stamp_ns``) of rows ``(ids, stamps, states (M, 6),
    status, direction, classes, confidences)``."""
    if cols is None:
        return {"stamp_ns": np.zeros(0, np.int64), "ids": np.zeros(0, np.uint64),
                **{k: np.zeros(0) for k in ("x", "y", "length", "width", "height", "speed",
                                             "confidences")},
                "direction": np.zeros(0, np.int8), "classes": np.zeros(0, np.uint8),
                "status": np.zeros(0, np.uint8)}
    vid, stamp, s, status, direction, cls, conf = cols
    return {"stamp_ns": stamp, "ids": vid.astype(np.uint64), "x": s[:, 0], "y": s[:, 1],
            "length": s[:, 2], "width": s[:, 3], "height": s[:, 4], "speed": s[:, 5],
            "direction": direction, "classes": cls, "confidences": conf, "status": status}

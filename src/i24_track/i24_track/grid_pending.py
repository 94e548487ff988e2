"""The two buffers of streamed resampling onto the App. 6.1 evaluation grid (rule 3,
:mod:`i24_track.grid_resample`): the frames of one stamp merged into one sample per id, and
the grid frames written piece by piece until they are complete.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.state_table import STATE_COLUMNS

__all__ = ["Columns", "PendingGrid", "StampGroups", "stamp_groups"]

#: One column per TracksArray field (:data:`~i24_track.state_table.STATE_COLUMNS`), (N,) each.
Columns = dict[str, np.ndarray]
#: A stamp (ns) and, per id there (sorted), its first and its last state at that stamp.
Group = tuple[int, Columns, Columns]


class StampGroups:
    """Frames in stamp order to :data:`Group` s: consecutive frames of one stamp merged.

    ``interpolate_frames`` sorts an id's states by stamp (stably): between two stamps it
    interpolates from the last state of the earlier to the first state of the later, and it
    holds the last one; so one stamp's duplicates reduce to the first and the last.
    """

    def __init__(self, where: str) -> None:
        self.where = where
        self._stamp: int | None = None
        self._frames: list[TracksArray] = []

    def push(self, frame: TracksArray) -> list[Group]:
        """The group finished by ``frame`` (if any); empty frames are skipped."""
        if not len(frame):
            return []
        stamp = int(frame.stamp_ns)
        if self._stamp is not None and stamp < self._stamp:
            raise I24Error(f"{self.where}: a frame at {stamp} ns after one at {self._stamp} "
                           "ns; the streamed evaluation reads frames in stamp order")
        out = self.finish() if stamp != self._stamp else []
        self._stamp = stamp
        self._frames.append(frame)
        return out

    def finish(self) -> list[Group]:
        """The last group (if any)."""
        if not self._frames:
            return []
        frames, self._frames = self._frames, []
        cols = {k: np.concatenate([getattr(f, k) for f in frames]) if len(frames) > 1
                else getattr(frames[0], k) for k in STATE_COLUMNS}
        order = np.argsort(cols["ids"], kind="stable")
        ids = cols["ids"][order]
        head = np.r_[True, ids[1:] != ids[:-1]]
        if head.all():
            last = first = {k: v[order] for k, v in cols.items()}
        else:
            tail = np.r_[ids[1:] != ids[:-1], True]
            first = {k: v[order[head]] for k, v in cols.items()}
            last = {k: v[order[tail]] for k, v in cols.items()}
        return [(int(self._stamp), first, last)]   # type: ignore[arg-type]


def stamp_groups(where: str) -> StampGroups:
    """A fresh :class:`StampGroups` (``where``: the bag and topic, for errors)."""
    return StampGroups(where)


class PendingGrid:
    """Grid frames being written: pieces of states per grid instant, popped in order once
    complete, each frame's states sorted by id (as ``interpolate_frames`` orders them)."""

    def __init__(self, grid: np.ndarray) -> None:
        self.grid = grid
        self.next = 0
        self._pieces: dict[int, list[Columns]] = {}

    def __len__(self) -> int:
        """Grid instants holding pieces."""
        return len(self._pieces)

    def add(self, gi: np.ndarray, cols: Columns) -> None:
        """States (``cols``, (N,) each) at grid indices ``gi`` (N,), none already popped."""
        if not len(gi):
            return
        if int(gi.min()) < self.next:
            raise I24Error(f"a state at grid instant {int(self.grid[int(gi.min())])} ns, "
                           "after its frame was complete")
        if gi[0] == gi[-1] and (len(gi) == 1 or bool(np.all(gi == gi[0]))):
            self._pieces.setdefault(int(gi[0]), []).append(cols)
            return
        order = np.argsort(gi, kind="stable")
        gi = gi[order]
        cuts = np.flatnonzero(gi[1:] != gi[:-1]) + 1
        for a, b in zip(np.r_[0, cuts].tolist(), np.r_[cuts, len(gi)].tolist(), strict=True):
            self._pieces.setdefault(int(gi[a]), []).append(
                {k: v[order[a:b]] for k, v in cols.items()})

    def pop_before(self, limit_ns: int | None) -> Iterator[TracksArray]:
        """The frames of the grid instants before ``limit_ns`` (None: all that are left)."""
        stop = len(self.grid) if limit_ns is None else \
            int(np.searchsorted(self.grid, limit_ns, side="left"))
        while self.next < stop:
            i = self.next
            self.next += 1
            yield self._frame(i, self._pieces.pop(i, []))

    def _frame(self, i: int, pieces: list[Columns]) -> TracksArray:
        stamp = int(self.grid[i])
        if not pieces:
            return TracksArray(stamp_ns=stamp)
        cols = pieces[0] if len(pieces) == 1 else \
            {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
        order = np.argsort(cols["ids"], kind="stable")
        return TracksArray(stamp_ns=stamp, **{k: v[order] for k, v in cols.items()})

"""The tracklets of a tracks table and what linking compares of them: their two ends.

A tracks table is every state of a tracker's output as columns
(:data:`~i24_track.state_table.STATE_COLUMNS` plus ``stamp_ns``), sorted by (id, stamp):
:func:`~i24_track.state_table.states_by_track` of its frames.  Rows with status
``CONFIRMED`` are the tracker's measured states (a box was matched there); the others it
interpolated.  A tracklet's ends are its first and last measured states.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import TrackStatus

__all__ = ["SPEED_SETTLE_ROWS", "Tracklets", "majority_class", "table_starts"]

#: A tracklet's start speed is read this many measured rows after its birth (the birth's
#: is only the tracker's prior).
SPEED_SETTLE_ROWS = 10


def table_starts(ids: np.ndarray) -> np.ndarray:
    """(T + 1,) row offsets of the runs of equal ``ids`` (N,) (sorted by id)."""
    ids = np.asarray(ids)
    if not len(ids):
        return np.zeros(1, np.int64)
    return np.r_[0, np.flatnonzero(ids[1:] != ids[:-1]) + 1, len(ids)].astype(np.int64)


def majority_class(classes: np.ndarray, owner: np.ndarray, n: int,
                   weight: np.ndarray | None = None) -> np.ndarray:
    """(n,) for each of n groups the class most of its rows have (``classes``, ``owner``
    (M,): each row's class and group; ``weight`` (M,): each row's vote, default 1)."""
    cls = np.asarray(classes, np.int64)
    k = int(cls.max(initial=0)) + 1
    votes = np.bincount(np.asarray(owner, np.int64) * k + cls, weight, minlength=n * k)
    return votes.reshape(n, k).argmax(axis=1)


@dataclass(frozen=True)
class Tracklets:
    """T tracklets of a tracks table.

    Attributes:
        ids: (T,) uint64 track ids.
        starts: (T + 1,) int64 row offsets into the table (tracklet t: ``starts[t]:
            starts[t + 1]``).
        t0, t1: (T,) int64 stamps (ns) of the first and the last measured state.
        head, tail: (T, 6) float64 [x, y, l, w, h, v] at those states (ft, ft/s; the head's
            speed read ``SPEED_SETTLE_ROWS`` measured rows in, or at the tail if sooner).
        size: (T, 3) float64 mean l, w, h of the measured states (ft).
        direction: (T,) int8 (+1 EB, -1 WB).  classes: (T,) int64 the class most measured
            states have.  measured: (T,) int64 measured states.
    """

    ids: np.ndarray
    starts: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    head: np.ndarray
    tail: np.ndarray
    size: np.ndarray
    direction: np.ndarray
    classes: np.ndarray
    measured: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.ids)
        if len(self.starts) != n + 1 or self.head.shape != (n, 6) or self.size.shape != (n, 3):
            raise ValueError("Tracklets: ids (T,), starts (T + 1,), head / tail (T, 6) and "
                             "size (T, 3) must agree")

    def __len__(self) -> int:
        return len(self.ids)

    @classmethod
    def from_table(cls, table: Mapping[str, np.ndarray]) -> Tracklets:
        """The tracklets of a tracks table sorted by (id, stamp); a tracklet without a
        measured state takes all of its states as measured."""
        starts = table_starts(table["ids"])
        n = len(starts) - 1
        owner = np.repeat(np.arange(n), np.diff(starts))
        measured = np.asarray(table["status"]) == TrackStatus.CONFIRMED
        count = np.bincount(owner[measured], minlength=n)
        measured = measured | (count == 0)[owner]
        count = np.bincount(owner[measured], minlength=n)
        rows = np.flatnonzero(measured)              # measured rows, by tracklet then time
        first = np.r_[0, np.cumsum(count)[:-1]]      # index into rows of each first one
        head_at = rows[first + np.minimum(SPEED_SETTLE_ROWS, count - 1)]
        head, tail = rows[first], rows[first + count - 1]
        names = ("x", "y", "length", "width", "height", "speed")

        def at(index: np.ndarray) -> np.ndarray:    # (T, 6) states of one row each
            return np.column_stack([np.asarray(table[k], np.float64)[index] for k in names]) \
                if n else np.zeros((0, 6))

        head_state = at(head)
        head_state[:, 5] = np.asarray(table["speed"], np.float64)[head_at]
        owner_m = owner[rows]
        size = np.column_stack([np.bincount(owner_m, np.asarray(table[k])[rows], minlength=n)
                                for k in ("length", "width", "height")]) / \
            np.maximum(count, 1)[:, None]
        stamps = np.asarray(table["stamp_ns"], np.int64)
        return cls(ids=np.asarray(table["ids"])[starts[:-1]], starts=starts,
                   t0=stamps[head], t1=stamps[tail], head=head_state, tail=at(tail),
                   size=size.reshape(n, 3), direction=np.asarray(table["direction"],
                                                                 np.int8)[starts[:-1]],
                   classes=majority_class(np.asarray(table["classes"])[rows], owner_m, n),
                   measured=count)

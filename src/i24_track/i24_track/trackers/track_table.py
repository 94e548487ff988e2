"""The tracker's track table: every per-track array, the Kalman state included, as the
columns of one container, so that spawning (:meth:`TrackTable.concat`) and ending tracks
(:meth:`TrackTable.select`) are one operation each and keep every column in step.

The container is frozen (its columns cannot be swapped for others) but the columns are the
tracker's working arrays: a step writes matched rows in place (``table.hits[t] += 1``, the
filter's predict / update on ``x``, ``var``, ``xv``).  ``select`` and ``concat`` return a
new table of fresh arrays, so no two tables share a column.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from i24_msgs_py.errors import FieldError
from i24_track.kalman import STATE_DIM

__all__ = ["TRACK_COLUMNS", "TrackTable"]

#: (name, dtype, item shape) of every column, in field order.
TRACK_COLUMNS: tuple[tuple[str, np.dtype[Any], tuple[int, ...]], ...] = (
    ("ids", np.dtype(np.int64), ()),
    ("segment", np.dtype(np.int64), ()),
    ("born", np.dtype(np.int64), ()),
    ("last_seen", np.dtype(np.int64), ()),
    ("last_step", np.dtype(np.int64), ()),
    ("stamp", np.dtype(np.int64), ()),
    ("hits", np.dtype(np.int64), ()),
    ("direction", np.dtype(np.int8), ()),
    ("cls", np.dtype(np.uint8), ()),
    ("conf", np.dtype(np.float32), ()),
    ("x", np.dtype(np.float64), (STATE_DIM,)),
    ("var", np.dtype(np.float64), (STATE_DIM,)),
    ("xv", np.dtype(np.float64), (2,)),
)
_NAMES = tuple(name for name, _, _ in TRACK_COLUMNS)


@dataclass(frozen=True, eq=False, slots=True)
class TrackTable:
    """N live tracks, one row each (every column (N, ...)).

    Attributes:
        ids: int64 track ids.  segment: int64 row of the track in the trajectory log
            (-1: not recorded).
        born, last_seen, stamp: int64 ns: birth, last match, the time ``x`` is at.
        last_step: int64 the tracker step of the last match.  hits: int64 matches so far.
        direction: int8 +1 / -1.  cls: uint8 class id.  conf: float32 last confidence.
        x: (N, 6) float64 filter states [x, y, l, w, h, v] (ft, ft/s).
        var: (N, 6) float64 the covariances' diagonals.  xv: (N, 2) float64 their only
            off-diagonal entries [P[x, v], P[v, x]] (:class:`~i24_track.kalman.KalmanFilter`).
    """

    ids: np.ndarray
    segment: np.ndarray
    born: np.ndarray
    last_seen: np.ndarray
    last_step: np.ndarray
    stamp: np.ndarray
    hits: np.ndarray
    direction: np.ndarray
    cls: np.ndarray
    conf: np.ndarray
    x: np.ndarray
    var: np.ndarray
    xv: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.ids)
        for name, dtype, shape in TRACK_COLUMNS:
            col = getattr(self, name)
            if col.dtype != dtype or col.shape != (n, *shape):
                raise FieldError(f"TrackTable.{name}", f"{col.dtype} {col.shape} is not "
                                 f"{dtype} {(n, *shape)}")

    def __len__(self) -> int:
        return len(self.ids)

    @classmethod
    def empty(cls) -> TrackTable:
        """A table of no tracks."""
        return cls(*(np.zeros((0, *shape), dtype) for _, dtype, shape in TRACK_COLUMNS))

    @classmethod
    def rows(cls, /, **columns: np.ndarray) -> TrackTable:
        """A table of new rows from every column (each converted to its dtype)."""
        missing = set(_NAMES) - set(columns)
        if missing or len(columns) != len(_NAMES):
            raise TypeError(f"TrackTable.rows needs exactly the columns {', '.join(_NAMES)}")
        return cls(*(np.asarray(columns[name], dtype) for name, dtype, _ in TRACK_COLUMNS))

    def select(self, index: np.ndarray) -> TrackTable:
        """The rows where ``index`` (bool (N,) mask or int rows) holds, as a new table."""
        return _trusted([getattr(self, name)[index] for name in _NAMES])

    def concat(self, other: TrackTable) -> TrackTable:
        """This table's rows, then ``other``'s, as a new table."""
        return _trusted([np.concatenate([getattr(self, name), getattr(other, name)])
                         for name in _NAMES])


def _trusted(columns: list[np.ndarray]) -> TrackTable:
    """A table of ``columns`` (in field order) made from valid tables: not checked again."""
    table = object.__new__(TrackTable)
    for name, col in zip(_NAMES, columns, strict=True):
        object.__setattr__(table, name, col)
    return table

"""Track states as one table of columns, and back to per-stamp frames.

Evaluation (interpolation onto the App. 6.1 grid), export and the I24V importers all move
between ``TracksArray`` frames (one per stamp) and a flat table of every state; these two
functions are that move, vectorized (no loop per state).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import fields

import numpy as np

from i24_msgs_py.arrays import TracksArray

__all__ = ["STATE_COLUMNS", "frame_columns", "frames_from_table", "states_by_track"]

#: the per-state columns of a TracksArray (every field but ``stamp_ns``)
STATE_COLUMNS = tuple(f.name for f in fields(TracksArray) if f.name != "stamp_ns")


def frame_columns(frames: Sequence[TracksArray]) -> dict[str, np.ndarray]:
    """Every state of ``frames`` as columns :data:`STATE_COLUMNS` plus ``stamp_ns`` (int64),
    in the frames' order."""
    cols = {name: np.concatenate([getattr(t, name) for t in frames] or [np.zeros(0)])
            for name in STATE_COLUMNS}
    cols["stamp_ns"] = np.concatenate([np.full(len(t), t.stamp_ns, np.int64) for t in frames]
                                      or [np.zeros(0, np.int64)])
    return cols


def states_by_track(frames: Sequence[TracksArray]) -> dict[str, np.ndarray]:
    """:func:`frame_columns` sorted by (id, stamp)."""
    cols = frame_columns(frames)
    order = np.lexsort((cols["stamp_ns"], cols["ids"]))
    return {k: v[order] for k, v in cols.items()}


def frames_from_table(stamps_ns: np.ndarray, columns: Mapping[str, np.ndarray],
                      at: np.ndarray | None = None) -> list[TracksArray]:
    """One TracksArray per distinct stamp of ``stamps_ns`` (N,), in time order, or per
    instant of ``at`` (empty where no state has it); rows of one stamp keep their order.
    ``columns``: :data:`STATE_COLUMNS`, each (N,)."""
    stamps = np.asarray(stamps_ns, np.int64)
    order = np.argsort(stamps, kind="stable")
    stamps = stamps[order]
    cols = {k: np.asarray(columns[k])[order] for k in STATE_COLUMNS}
    keys = np.unique(stamps) if at is None else np.asarray(at, np.int64)
    lo = np.searchsorted(stamps, keys, side="left")
    hi = np.searchsorted(stamps, keys, side="right")
    return [TracksArray(stamp_ns=int(t), **{k: v[a:b] for k, v in cols.items()})
            for t, a, b in zip(keys.tolist(), lo.tolist(), hi.tolist(), strict=True)]

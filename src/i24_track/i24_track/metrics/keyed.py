"""Growing tables for streaming evaluation: raw ids to dense indices, and sums per key.

Both grow with the number of distinct ids (or id pairs), never with the number of steps.
"""

from __future__ import annotations

import numpy as np

from i24_msgs_py.errors import ConfigError

__all__ = ["DIRECT_IDS", "PAIR_SHIFT", "IdIndex", "KeyedSums", "pair_key", "split_pair_key"]

#: Pair keys are ``gt << PAIR_SHIFT | tracker`` of dense ids (each < 2**31).
PAIR_SHIFT = 32
_MAX_DENSE = 2**31
#: Raw ids in [0, 2**22) are looked up in a table (32 MB at most).
DIRECT_IDS = 2**22


def pair_key(gt: np.ndarray, tracker: np.ndarray) -> np.ndarray:
    """(N,) int64 key of each (dense truth id, dense tracker id) pair, ordered row-major."""
    return (np.asarray(gt, np.int64) << PAIR_SHIFT) | np.asarray(tracker, np.int64)


def split_pair_key(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`pair_key`: (truth ids, tracker ids)."""
    key = np.asarray(key, np.int64)
    return key >> PAIR_SHIFT, key & ((1 << PAIR_SHIFT) - 1)


class IdIndex:
    """Raw int64 ids to dense indices 0..n-1, numbered in order of first appearance.

    While every id lies in [0, ``DIRECT_IDS``) a table indexed by raw id answers (a gather);
    after the first id outside it, a sorted array of the known ids (a binary search).
    """

    def __init__(self) -> None:
        self._table: np.ndarray | None = np.zeros(0, np.int64)  # dense index by raw id, -1
        self._keys = np.zeros(0, np.int64)      # sorted mode: known raw ids, sorted
        self._dense = np.zeros(0, np.int64)     # sorted mode: dense index of each key
        self._parts: list[np.ndarray] = []      # raw ids in dense order, in pieces
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def _append(self, new: np.ndarray) -> None:
        if self._n + len(new) > _MAX_DENSE:
            raise ValueError(f"more than {_MAX_DENSE} distinct ids")
        self._parts.append(new)
        self._n += len(new)

    def lookup(self, raw: np.ndarray) -> np.ndarray:
        """(N,) int64 dense index of each raw id; unseen ids are appended (sorted)."""
        raw = np.asarray(raw, np.int64)
        if not len(raw):
            return np.zeros(0, np.int64)
        if self._table is not None and (raw.min() < 0 or raw.max() >= DIRECT_IDS):
            known = self.raw_ids()
            self._keys, self._dense = np.sort(known), np.argsort(known)
            self._table = None
        if self._table is not None:
            top = int(raw.max())
            if top >= len(self._table):
                grown = np.full(min(max(top + 1, 2 * len(self._table)), DIRECT_IDS), -1)
                grown[:len(self._table)] = self._table
                self._table = grown
            dense = self._table[raw]
            miss = dense < 0
            if miss.any():
                new = np.unique(raw[miss])
                self._table[new] = np.arange(self._n, self._n + len(new))
                self._append(new)
                dense = self._table[raw]
            return dense
        pos = np.searchsorted(self._keys, raw)
        hit = self._keys[np.minimum(pos, len(self._keys) - 1)] == raw if len(self._keys) else \
            np.zeros(len(raw), bool)
        if not hit.all():
            new = np.unique(raw[~hit])
            at = np.searchsorted(self._keys, new)
            self._keys = np.insert(self._keys, at, new)
            self._dense = np.insert(self._dense, at, np.arange(self._n, self._n + len(new)))
            self._append(new)
            pos = np.searchsorted(self._keys, raw)
        return self._dense[pos]

    def raw_ids(self) -> np.ndarray:
        """(n,) raw id of each dense index."""
        return np.concatenate([np.zeros(0, np.int64), *self._parts])

    def sorted_rank(self) -> np.ndarray:
        """(n,) rank of each dense index among the raw ids sorted by value (the numbering
        :class:`~i24_track.metrics.sequence.EvalSequence` uses)."""
        rank = np.empty(self._n, np.int64)
        rank[np.argsort(self.raw_ids(), kind="stable")] = np.arange(self._n)
        return rank


class KeyedSums:
    """Per int64 key, the sum of (width,) float64 value rows added batch after batch.

    Parts are merged when they outgrow the merged table (amortized O(n log n) in the number
    of rows added; memory O(distinct keys + one batch)).
    """

    def __init__(self, width: int) -> None:
        if width < 1:
            raise ConfigError(f"width must be >= 1, got {width}")
        self._width = width
        self._keys = [np.zeros(0, np.int64)]
        self._values = [np.zeros((0, width))]
        self._merged = 0     # rows in the merged (first) part
        self._pending = 0    # rows in the other parts

    def add(self, keys: np.ndarray, values: np.ndarray) -> None:
        """Add rows ``values`` (N, width) at ``keys`` (N,); keys may repeat."""
        keys = np.asarray(keys, np.int64)
        values = np.asarray(values, np.float64).reshape(len(keys), self._width)
        if not len(keys):
            return
        self._keys.append(keys)
        self._values.append(values)
        self._pending += len(keys)
        if self._pending > self._merged:
            self._merge()

    def _merge(self) -> None:
        keys = np.concatenate(self._keys)
        values = np.concatenate(self._values)
        order = np.argsort(keys, kind="stable")
        keys, values = keys[order], values[order]
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if len(keys) else \
            np.zeros(0, np.int64)
        self._keys = [keys[starts]]
        self._values = [np.add.reduceat(values, starts, axis=0) if len(starts) else values]
        self._merged, self._pending = len(starts), 0

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """(U,) sorted distinct keys and (U, width) their sums."""
        if self._pending:
            self._merge()
        return self._keys[0], self._values[0]

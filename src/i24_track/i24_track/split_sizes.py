"""Exact one-pass median sizes (App. 6.1 rule 5: one median l, w, h per tracklet over its
whole life).

:func:`~i24_track.eval_stream.stream_size_table` takes an id's median once a chunk of frames
ends without it; an id back after such a chunk end (a gap in its frames across it) would get
the median of one run only.  :class:`SplitRuns` finds those ids while the same frames are
read (a frame index per id), and :func:`with_exact_sizes` reads their states alone once
more, so the table equals :func:`~i24_track.metrics.sizes.median_size_table` of everything.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import ConfigError
from i24_track.eval_stream import stream_size_table
from i24_track.metrics.keyed import IdIndex
from i24_track.metrics.sizes import SIZES, SizeTable, median_size_table

__all__ = ["SIZE_CHUNK_FRAMES", "SplitRuns", "exact_size_table", "with_exact_sizes"]

#: Frames per chunk of :func:`~i24_track.eval_stream.stream_size_table` (its default).
SIZE_CHUNK_FRAMES = 3000
_GROW = 2


class SplitRuns:
    """Ids whose frames have a gap across a chunk end (frame ``k * chunk``, 1-based, over
    every frame read, empty ones too): those the chunked medians split.  Feed every frame to
    :meth:`add`, as the size table reads them."""

    def __init__(self, chunk: int = SIZE_CHUNK_FRAMES) -> None:
        if chunk < 1:
            raise ConfigError(f"chunk must be >= 1 frame, got {chunk}")
        self.chunk = chunk
        self._index = IdIndex()
        self._last = np.zeros(0, np.int64)       # 1-based index of each id's last frame
        self._split = np.zeros(0, bool)
        self._frames = 0

    def add(self, frame: TracksArray) -> None:
        self._frames += 1
        if not len(frame):
            return
        n_before = len(self._index)
        slot = self._index.lookup(np.asarray(frame.ids).astype(np.int64))
        if len(self._index) > len(self._last):
            size = max(len(self._index), _GROW * len(self._last))
            last, split = np.zeros(size, np.int64), np.zeros(size, bool)
            last[:len(self._last)], split[:len(self._split)] = self._last, self._split
            self._last, self._split = last, split
        k = self._frames
        old = slot[slot < n_before]
        # absent from a chunk's last frame p < m * chunk < k: settled there, then back
        self._split[old[(k - 1) // self.chunk > self._last[old] // self.chunk]] = True
        self._last[slot] = k

    def ids(self) -> np.ndarray:
        """(S,) int64 sorted ids split so far."""
        return np.sort(self._index.raw_ids()[self._split[:len(self._index)]])


def with_exact_sizes(table: SizeTable, split_ids: np.ndarray,
                     frames: Callable[[], Iterator[TracksArray]]) -> SizeTable:
    """``table`` with the medians of ``split_ids`` taken over all their states (one more
    reading of ``frames``, keeping only theirs); ``table`` itself where there are none."""
    if not len(split_ids):
        return table
    split = np.asarray(split_ids, np.int64)

    def theirs() -> Iterator[TracksArray]:
        for f in frames():
            ids = np.asarray(f.ids).astype(np.int64)
            pos = np.minimum(np.searchsorted(split, ids), len(split) - 1)
            yield f.select(split[pos] == ids)

    exact = median_size_table(theirs())
    rows = table.index(exact.ids)
    cols = {k: getattr(table, k).copy() for k in SIZES}
    for k in SIZES:
        cols[k][rows] = getattr(exact, k)
    return dataclasses.replace(table, **cols)


def exact_size_table(frames: Callable[[], Iterator[TracksArray]],
                     *taps: Callable[[TracksArray], None]) -> SizeTable:
    """One median l, w, h per track id over its whole life from a reading of ``frames()``
    (the chunked one-pass table, each frame also shown to ``taps``), plus a second reading
    of only the ids a chunk end split, if any: equal to
    :func:`~i24_track.metrics.sizes.median_size_table` of every frame."""
    runs = SplitRuns(SIZE_CHUNK_FRAMES)

    def tapped() -> Iterator[TracksArray]:
        for frame in frames():
            for tap in (*taps, runs.add):
                tap(frame)
            yield frame

    return with_exact_sizes(stream_size_table(tapped(), SIZE_CHUNK_FRAMES), runs.ids(), frames)

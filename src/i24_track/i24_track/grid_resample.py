"""Rule 3 of the seed's App. 6.1 protocol, streamed: frames read in stamp order resampled
onto the evaluation grid, one frame per grid instant, equal to
:func:`i24_track.protocol.interpolate_frames` of all the frames at once.

Each id's x, y and speed are interpolated linearly (the arithmetic of ``np.interp``) at the
grid instants of its own first-to-last span; its other fields are held from its last sample
at or before the instant.  A grid instant ``g`` with ``t0 <= g < t1`` (two samples of an id)
is known once ``t1`` is read, so a frame of the grid is complete once the reading is past
``g + max_wait``: every id alive at ``g`` has then given its next sample, except where that
sample is more than ``max_wait`` after the one before.  Those gaps (*bridges*: a few rows,
one per long gap) are found by a first reading (:class:`BridgeScan`) and written ahead.

Memory: one small row per id seen (its last sample), ``max_wait`` of grid frames, the
bridges; nothing grows with the number of frames.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.grid_pending import Columns, PendingGrid, stamp_groups
from i24_track.metrics.keyed import IdIndex
from i24_track.state_table import STATE_COLUMNS

__all__ = ["DEFAULT_MAX_WAIT_S", "INTERPOLATED", "BridgeScan", "Bridges", "ResampleError",
           "interp_between", "resample"]

#: Gaps between two samples of an id up to this long are waited for (s); longer ones are
#: bridges, read ahead by the first pass.
DEFAULT_MAX_WAIT_S = 2.0
#: The fields interpolated (the others are held), as :func:`~i24_track.protocol.interpolate_frames`.
INTERPOLATED = ("x", "y", "speed")
_NS = 1_000_000_000
_GROW = 2


class ResampleError(I24Error):
    """The second reading of a stream disagrees with its first (the bag changed?)."""


def interp_between(t0: np.ndarray, t1: np.ndarray, v0: np.ndarray, v1: np.ndarray,
                   at: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(N,) float64 ``np.interp(at, [t0, t1], [v0, v1])`` element-wise, with ``np.interp``'s
    own arithmetic (so equal to it bit for bit on the whole of a track's samples): times
    (int64 ns) taken relative to ``origin`` (each id's first stamp) as float64, ``t0 <= at <
    t1``; at ``at == t0`` the value ``v0`` itself; NaN results retried from ``t1`` as numpy
    does."""
    x0 = (t0 - origin).astype(np.float64)
    x1 = (t1 - origin).astype(np.float64)
    x = (at - origin).astype(np.float64)
    y0, y1 = np.asarray(v0, np.float64), np.asarray(v1, np.float64)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        slope = (y1 - y0) / (x1 - x0)
        out = slope * (x - x0) + y0
        bad = np.isnan(out)
        if bad.any():
            out[bad] = (slope * (x - x1) + y1)[bad]
            still = np.isnan(out) & (y0 == y1)
            out[still] = y0[still]
    return np.where(x == x0, y0, out)


@dataclass(frozen=True, eq=False)
class Bridges:
    """The long gaps of a stream: per (id, sample stamp ``t0``) whose next sample is more than
    ``max_wait`` later, that sample's stamp and interpolated fields.

    Attributes:
        t0, t1: (B,) int64 ns; ids: (B,) uint64; sorted by (t0, id).
        x, y, speed: (B,) float64, the first state of the id at ``t1``.
    """

    t0: np.ndarray
    ids: np.ndarray
    t1: np.ndarray
    x: np.ndarray
    y: np.ndarray
    speed: np.ndarray

    @classmethod
    def empty(cls) -> Bridges:
        z = np.zeros(0, np.int64)
        return cls(z, np.zeros(0, np.uint64), z, *(np.zeros(0) for _ in INTERPOLATED))

    def __len__(self) -> int:
        return len(self.t0)

    def at(self, stamp_ns: int) -> slice:
        """The rows whose gap starts at ``stamp_ns``."""
        lo, hi = np.searchsorted(self.t0, [stamp_ns, stamp_ns + 1])
        return slice(int(lo), int(hi))


class BridgeScan:
    """First reading of a stream: its time range (non-empty frames) and its :class:`Bridges`.
    Feed every frame to :meth:`add` in stamp order, then call :meth:`result`."""

    def __init__(self, where: str, max_wait_s: float = DEFAULT_MAX_WAIT_S) -> None:
        self.where = where
        self.wait_ns = int(round(max_wait_s * _NS))
        self._index = IdIndex()
        self._last = np.zeros(0, np.int64)
        self._rows: list[tuple[np.ndarray, ...]] = []
        self._groups = stamp_groups(where)
        self.range: tuple[int, int] | None = None

    def add(self, frame: TracksArray) -> None:
        for group in self._groups.push(frame):
            self._scan(*group)

    def _scan(self, t: int, first: Columns, last: Columns) -> None:
        del last
        ids = first["ids"]
        n_before = len(self._index)
        slot = self._index.lookup(ids.astype(np.int64))
        if len(self._index) > len(self._last):
            grown = np.zeros(max(len(self._index), _GROW * len(self._last)), np.int64)
            grown[:len(self._last)] = self._last
            self._last = grown
        old = slot < n_before
        gap = np.flatnonzero(old & (t - self._last[slot] > self.wait_ns))
        if len(gap):
            self._rows.append((self._last[slot[gap]], ids[gap], np.full(len(gap), t, np.int64),
                               *(first[k][gap].astype(np.float64) for k in INTERPOLATED)))
        self._last[slot] = t
        self.range = (t, t) if self.range is None else (self.range[0], t)

    def result(self) -> Bridges:
        """The bridges of everything added (the last stamp's frames included)."""
        for group in self._groups.finish():
            self._scan(*group)
        if not self._rows:
            return Bridges.empty()
        cols = [np.concatenate(c) for c in zip(*self._rows, strict=True)]
        order = np.lexsort((cols[1], cols[0]))
        return Bridges(*(c[order] for c in cols))


class _Carry:
    """Per id seen: its first stamp, last sample (stamp, state) and whether it is live or
    bridged; the live ids as a list of slots."""

    def __init__(self) -> None:
        self.index = IdIndex()
        self.first = np.zeros(0, np.int64)
        self.prev = np.zeros(0, np.int64)
        self.bridged = np.zeros(0, bool)
        self.state: Columns = {}
        self.live = np.zeros(0, np.int64)

    def slots(self, ids: np.ndarray, like: Columns) -> tuple[np.ndarray, np.ndarray]:
        """(slot of each id, whether it was seen before); the tables grown for new ids."""
        n_before = len(self.index)
        slot = self.index.lookup(ids.astype(np.int64))
        n = len(self.index)
        if n > len(self.first):
            size = max(n, _GROW * len(self.first))
            self.first, self.prev = (_grown(a, size) for a in (self.first, self.prev))
            self.bridged = _grown(self.bridged, size)
            self.state = {k: _grown(self.state.get(k, np.zeros(0, like[k].dtype)), size)
                          for k in STATE_COLUMNS}
        return slot, slot < n_before


def _grown(a: np.ndarray, size: int) -> np.ndarray:
    out = np.zeros(size, a.dtype)
    out[:len(a)] = a
    return out


def _spread(grid: np.ndarray, t0: np.ndarray, t1: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """For segments [t0, t1) (ns, (N,) each): (segment of each grid instant inside one, the
    instant's grid index), segment after segment."""
    i0 = np.searchsorted(grid, t0, side="left")
    i1 = np.searchsorted(grid, t1, side="left")
    counts = np.maximum(i1 - i0, 0)
    seg = np.repeat(np.arange(len(t0)), counts)
    within = np.arange(len(seg)) - np.repeat(np.cumsum(counts) - counts, counts)
    return seg, np.repeat(i0, counts) + within


class _Resampler:
    """The state of one resampling (:func:`resample`)."""

    def __init__(self, grid: np.ndarray, bridges: Bridges, wait_ns: int, where: str) -> None:
        self.grid, self.bridges, self.wait_ns, self.where = grid, bridges, wait_ns, where
        self.carry = _Carry()
        self.pending = PendingGrid(grid)

    def segments(self, slot: np.ndarray, t1: np.ndarray, right: Columns) -> None:
        """Write the grid instants in [last sample, t1) of the ids at ``slot``, interpolated
        towards ``right`` (x, y, speed at ``t1``)."""
        c = self.carry
        seg, gi = _spread(self.grid, c.prev[slot], t1)
        if not len(seg):
            return
        s = slot[seg]
        cols = {k: c.state[k][s] for k in STATE_COLUMNS if k not in INTERPOLATED}
        at = self.grid[gi]
        for k in INTERPOLATED:
            cols[k] = interp_between(c.prev[s], t1[seg], c.state[k][s], right[k][seg], at,
                                     c.first[s])
        self.pending.add(gi, cols)

    def end(self, slot: np.ndarray) -> None:
        """The ids at ``slot`` have no later sample: their last one, where it is on the grid."""
        c = self.carry
        stamp = c.prev[slot]
        gi = np.searchsorted(self.grid, stamp, side="left")
        on = np.flatnonzero((gi < len(self.grid)) & (self.grid[np.minimum(gi, len(self.grid)
                                                                          - 1)] == stamp))
        if len(on):
            s = slot[on]
            self.pending.add(gi[on], {k: c.state[k][s] for k in STATE_COLUMNS})

    def advance(self, t: int) -> Iterator[TracksArray]:
        """Before the samples at ``t``: end the ids silent for more than the wait, then the
        grid frames no later sample can change."""
        c = self.carry
        live = c.live
        gone = (c.prev[live] + self.wait_ns < t) & ~c.bridged[live]
        if gone.any():
            self.end(live[gone])
            c.live = live[~gone]
        yield from self.pending.pop_before(t - self.wait_ns)

    def add(self, t: int, first: Columns, last: Columns) -> None:
        """The samples at ``t`` (ids sorted, once each: the first and the last state of each
        id at ``t``)."""
        c = self.carry
        slot, old = c.slots(last["ids"], last)
        if old.any():
            back = old & ~np.isin(slot, c.live)
            if back.any():
                k = int(np.flatnonzero(back)[0])
                raise ResampleError(f"{self.where}: track {int(last['ids'][k])} back at {t} ns "
                                    f"after {int(c.prev[slot[k]])} ns, a gap the first "
                                    "reading did not have (did the bag change?)")
            waiting = np.flatnonzero(old & ~c.bridged[slot])
            self.segments(slot[waiting], np.full(len(waiting), t, np.int64),
                          {k: first[k][waiting] for k in INTERPOLATED})
            c.bridged[slot[old]] = False
        new = slot[~old]
        c.first[new] = t
        c.live = np.concatenate([c.live, new])
        c.prev[slot] = t
        for col in STATE_COLUMNS:
            c.state[col][slot] = last[col]
        self.bridge(t, last["ids"], slot)

    def bridge(self, t: int, ids: np.ndarray, slot: np.ndarray) -> None:
        """Write ahead the gaps that start at ``t`` (from the first reading); ``ids`` (N,)
        uint64 sorted, at ``slot``."""
        b = self.bridges
        rows = b.at(t)
        if rows.start == rows.stop:
            return
        pos = np.searchsorted(ids, b.ids[rows])
        ok = (pos < len(ids)) & (ids[np.minimum(pos, len(ids) - 1)] == b.ids[rows])
        if not ok.all():
            raise ResampleError(f"{self.where}: track {int(b.ids[rows][~ok][0])} missing at "
                                f"{t} ns, where the first reading had it (did the bag "
                                "change?)")
        s = slot[pos]
        self.segments(s, b.t1[rows], {k: getattr(b, k)[rows] for k in INTERPOLATED})
        self.carry.bridged[s] = True

    def finish(self) -> Iterator[TracksArray]:
        c = self.carry
        if c.bridged[c.live].any():
            raise ResampleError(f"{self.where}: ended before a sample the first reading had "
                                "(did the bag change?)")
        self.end(c.live)
        c.live = np.zeros(0, np.int64)
        yield from self.pending.pop_before(None)


def resample(frames: Iterable[TracksArray], grid_ns: np.ndarray, bridges: Bridges,
             where: str, max_wait_s: float = DEFAULT_MAX_WAIT_S) -> Iterator[TracksArray]:
    """One TracksArray per instant of ``grid_ns`` (int64 ns, increasing), in order: the
    frames' tracks interpolated there (``interpolate_frames(frames, grid_ns)``).

    Args:
        frames: in stamp order (read to their end); empty frames are skipped.
        bridges: the frames' gaps longer than ``max_wait_s`` (:class:`BridgeScan` of the same
            frames, same ``max_wait_s``).
        where: names the stream in errors (bag and topic).
    Raises:
        I24Error: a stamp before the one of the frame before; :class:`ResampleError` where the
            frames disagree with ``bridges``.
    """
    grid = np.asarray(grid_ns, np.int64)
    r = _Resampler(grid, bridges, int(round(max_wait_s * _NS)), where)
    groups = stamp_groups(where)
    for frame in frames:
        for t, first, last in groups.push(frame):
            yield from r.advance(t)
            r.add(t, first, last)
    for t, first, last in groups.finish():
        yield from r.advance(t)
        r.add(t, first, last)
    yield from r.finish()

"""The shards' tracks of one stamp joined into one set, one id per vehicle across seams.

Per stamp (:meth:`ShardMerger.update`):

1. ``recall``: each shard's track gets the merged id it had (its own id when new).
2. ``link``: within ``handoff_ft`` of each seam the two neighbours' tracks are paired
   (Hungarian on centre distance, gated by :class:`MergeConfig`); in a pair whose ids
   differ, a track that was never published takes its partner's id: the hand-off.  Two
   published ids never merge (that would rename a trajectory already out); such pairs are
   counted as ``conflicts``.
3. ``publish``: a pair is published once, by the shard owning its mean centre; every
   other track by the shard owning its centre (a shard's tracks in its neighbour's core
   are that neighbour's to publish).

Entries of tracks absent from a stamp are kept ``forget_after_steps`` steps, so a shard
whose message missed a stamp keeps its hand-offs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import check_settings, setting
from i24_track.assignment import sparse_assignment
from i24_track.shards import Shard, box_centres, check_shards

__all__ = ["MergeConfig", "ShardMerger"]

_COLUMNS = [c.name for c in TracksArray.COLUMNS]


@dataclass(frozen=True)
class MergeConfig:
    """Gates of the hand-off (two shards' tracks of one vehicle see the same boxes, so they
    agree to within a few feet).

    Attributes:
        gate_x_ft: most distance of the two centres along the road (ft).
        gate_y_ft: most distance across it (ft).
        handoff_ft: tracks are paired within this distance of the seam (ft): both shards'
            trackers are then past their births at the far ends of the overlap (keep it
            under the shards' ``overlap_ft``).
        forget_after_steps: steps a track absent from its shard's output keeps its id.
    """

    gate_x_ft: float = setting(6.0, gt=0, le=100, doc="most distance of two shards' "
                               "tracks of one vehicle along the road (ft)")
    gate_y_ft: float = setting(3.0, gt=0, le=24, doc="most distance across it (ft)")
    handoff_ft: float = setting(250.0, gt=0, le=10_000, doc="tracks are paired within this "
                                "distance of a seam (ft; under the shards' overlap)")
    forget_after_steps: int = setting(50, ge=1, le=1_000_000, doc="steps a track absent "
                                      "from its shard's output keeps its merged id")

    def __post_init__(self) -> None:
        check_settings(self, "MergeConfig")


def _stack(parts: Sequence[TracksArray], stamp_ns: int) -> TracksArray:
    cols = {c: np.concatenate([getattr(p, c) for p in parts]) for c in _COLUMNS}
    return TracksArray(stamp_ns=stamp_ns, **cols)


@dataclass
class _Rows:
    """The stamp's tracks of every shard, stacked, with their merge state."""

    tracks: TracksArray
    shard: np.ndarray      # (N,) index into the merger's shards
    centre: np.ndarray     # (N,) ft
    merged: np.ndarray     # (N,) int64 merged id
    shown: np.ndarray      # (N,) bool: published under ``merged`` before


class ShardMerger:
    """Joins the tracks of :class:`~i24_track.shards.Shard` trackers, stamp by stamp.

    Attributes:
        links: hand-offs made (a track took its neighbour's id).
        conflicts: pairs of one vehicle left with two published ids.
        duplicates: tracks not published because their id was out already this stamp.
    """

    def __init__(self, shards: Sequence[Shard], config: MergeConfig | None = None) -> None:
        check_shards(shards)
        self.shards = tuple(shards)
        self.config = config or MergeConfig()
        self._index = {s.name: k for k, s in enumerate(self.shards)}
        self._pairs = [(i, j, seam) for i, a in enumerate(self.shards)
                       for j, b in enumerate(self.shards)
                       if i < j and (seam := _seam(a, b)) is not None]
        self._ids = np.zeros(0, np.int64)      # known tracks, sorted by id
        self._merged = np.zeros(0, np.int64)
        self._shown = np.zeros(0, bool)
        self._age = np.zeros(0, np.int64)      # steps since seen
        self.links = self.conflicts = self.duplicates = 0

    def update(self, parts: Mapping[str, TracksArray], stamp_ns: int | None = None
               ) -> TracksArray:
        """One stamp: each shard's tracks (by shard name; a missing shard has none) ->
        the merged tracks, ids unique."""
        unknown = set(parts) - set(self._index)
        if unknown:
            raise ConfigError(f"tracks of unknown shard(s) {', '.join(sorted(unknown))}")
        if stamp_ns is None:
            stamp_ns = max((int(p.stamp_ns) for p in parts.values()), default=0)
        names = [n for n in parts if len(parts[n])]
        rows = self._recall(_stack([parts[n] for n in names] or [TracksArray(stamp_ns)],
                                   int(stamp_ns)),
                            np.repeat([self._index[n] for n in names],
                                      [len(parts[n]) for n in names]).astype(np.int64))
        winners, losers = self._link(rows)
        out = self._publish(rows, winners, losers)
        self._remember(rows, out)
        tracks = rows.tracks.select(out)
        return TracksArray.trusted(**{**{f.name: getattr(tracks, f.name)
                                         for f in fields(TracksArray)},
                                      "ids": rows.merged[out].astype(np.uint64)})

    def _recall(self, tracks: TracksArray, shard: np.ndarray) -> _Rows:
        ids = tracks.ids.astype(np.int64)
        merged, shown = ids.copy(), np.zeros(len(ids), bool)
        if len(self._ids):
            pos = np.minimum(np.searchsorted(self._ids, ids), len(self._ids) - 1)
            known = self._ids[pos] == ids
            merged[known] = self._merged[pos[known]]
            shown[known] = self._shown[pos[known]]
        centre = box_centres(tracks.x, tracks.length, tracks.direction)
        return _Rows(tracks, shard, centre, merged, shown)

    def _candidates(self, rows: _Rows, k: int, other: Shard, seam: float) -> np.ndarray:
        near = np.abs(rows.centre - seam) <= self.config.handoff_ft
        return np.flatnonzero((rows.shard == k) & other.serves(rows.tracks.direction) & near)

    def _link(self, rows: _Rows) -> tuple[np.ndarray, np.ndarray]:
        """Pairs in the overlaps; returns the rows publishing a pair and the rows not."""
        winners, losers = [], []
        g = self.config
        for i, j, seam in self._pairs:
            ra = self._candidates(rows, i, self.shards[j], seam)
            rb = self._candidates(rows, j, self.shards[i], seam)
            if not (len(ra) and len(rb)):
                continue
            dx = np.abs(rows.centre[ra][:, None] - rows.centre[rb][None, :]) / g.gate_x_ft
            dy = np.abs(rows.tracks.y[ra][:, None].astype(np.float64)
                        - rows.tracks.y[rb][None, :]) / g.gate_y_ft
            same = rows.tracks.direction[ra][:, None] == rows.tracks.direction[rb][None, :]
            ii, jj = np.nonzero(same & (dx <= 1) & (dy <= 1))
            mi, mj = sparse_assignment(ii, jj, (dx**2 + dy**2)[ii, jj], len(ra), len(rb))
            a, b = ra[mi], rb[mj]
            self._hand_off(rows, a, b)
            mean = (rows.centre[a] + rows.centre[b]) / 2
            lo, hi = self.shards[i].x_min_ft, self.shards[i].x_max_ft
            a_wins = (mean >= lo) & (mean < hi)
            winners += [a[a_wins], b[~a_wins]]
            losers += [a[~a_wins], b[a_wins]]
        return _cat(winners), _cat(losers)

    def _hand_off(self, rows: _Rows, a: np.ndarray, b: np.ndarray) -> None:
        """Paired rows ``a``, ``b`` (same length): a fresh track takes its partner's id,
        unless its shard has a live track with that id already."""
        ga, gb = rows.merged[a], rows.merged[b]
        ids = rows.tracks.ids.astype(np.int64)
        fresh = ~rows.shown & (rows.merged == ids)
        differ = ga != gb
        take_b = differ & fresh[b]                 # b takes a's id
        take_a = differ & ~fresh[b] & fresh[a]     # a takes b's id
        for rows_to, new in ((b[take_b], ga[take_b]), (a[take_a], gb[take_a])):
            ok = np.ones(len(rows_to), bool)
            for k in np.unique(rows.shard[rows_to]):
                here = rows.shard[rows_to] == k
                ok[here] = ~np.isin(new[here], rows.merged[rows.shard == k])
            rows.merged[rows_to[ok]] = new[ok]
            self.links += int(ok.sum())
            self.conflicts += int((~ok).sum())
        self.conflicts += int((differ & ~fresh[a] & ~fresh[b]).sum())

    def _publish(self, rows: _Rows, winners: np.ndarray, losers: np.ndarray) -> np.ndarray:
        owned = np.zeros(len(rows.merged), bool)
        for k, shard in enumerate(self.shards):
            mine = rows.shard == k
            owned[mine] = shard.owns(rows.centre[mine], rows.tracks.direction[mine])
        owned[losers] = False
        owned[winners] = True
        out = np.flatnonzero(owned)
        _, first = np.unique(rows.merged[out], return_index=True)
        self.duplicates += len(out) - len(first)
        return np.sort(out[first])

    def _remember(self, rows: _Rows, out: np.ndarray) -> None:
        shown = rows.shown.copy()
        shown[out] = True
        ids = rows.tracks.ids.astype(np.int64)
        gone = ~np.isin(self._ids, ids) & (self._age + 1 < self.config.forget_after_steps)
        all_ids = np.concatenate([ids, self._ids[gone]])
        order = np.argsort(all_ids, kind="stable")
        self._ids = all_ids[order]
        self._merged = np.concatenate([rows.merged, self._merged[gone]])[order]
        self._shown = np.concatenate([shown, self._shown[gone]])[order]
        self._age = np.concatenate([np.zeros(len(ids), np.int64), self._age[gone] + 1])[order]


def _cat(parts: list[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def _seam(a: Shard, b: Shard) -> float | None:
    """The x (ft) where tracks pass between two shards: a common end of their cores, with
    a direction in common; None if they do not border."""
    if a.direction and b.direction and a.direction != b.direction:
        return None
    if a.x_max_ft == b.x_min_ft:
        return a.x_max_ft
    return b.x_max_ft if b.x_max_ft == a.x_min_ft else None

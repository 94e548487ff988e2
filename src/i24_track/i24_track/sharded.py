"""Sharded tracking offline, and the count of vehicles that keep one id across the seams.

:func:`track_sharded` runs one tracker per :class:`~i24_track.shards.Shard` on its boxes and
joins them with the :class:`~i24_track.shard_merge.ShardMerger`, exactly what the graph's
shard trackers and merger do with the network in between (the reference the distributed
run is compared with).  :func:`seam_crossings` counts, from the truth, the vehicles that
cross a seam while tracked and whether the track id just before the seam is the id just
after it.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_track.assignment import sparse_assignment
from i24_track.shard_merge import MergeConfig, ShardMerger
from i24_track.shards import Shard, box_centres, seams
from i24_track.step import Step
from i24_track.trackers import KalmanTracker, make_tracker

__all__ = ["SeamReport", "ShardedRun", "seam_crossings", "shard_trackers", "track_sharded"]

#: a truth vehicle and a track are one while their centres are this close (ft)
MATCH_GATE_X_FT = 10.0
MATCH_GATE_Y_FT = 6.0
#: a seam crossing is judged on the ids seen this far on either side of it (ft)
SEAM_WINDOW_FT = 150.0


def shard_trackers(shards: Sequence[Shard], tracker: str = "bytetrack_l2",
                   **overrides: Any) -> dict[str, KalmanTracker]:
    """One tracker per shard, each drawing ids from its shard's block."""
    return {s.name: make_tracker(tracker, ids=itertools.count(s.id_start), record=False,
                                 **overrides) for s in shards}


@dataclass(frozen=True)
class ShardedRun:
    """Merged tracks per step, each shard's own, and the merger's counters."""

    merged: list[TracksArray]
    per_shard: dict[str, list[TracksArray]]
    links: int
    conflicts: int


def track_sharded(steps: Iterable[Step], shards: Sequence[Shard],
                  tracker: str = "bytetrack_l2", merge: MergeConfig | None = None,
                  **overrides: Any) -> ShardedRun:
    """Every step through every shard's tracker (its boxes only), then the merger."""
    merger = ShardMerger(shards, merge)
    trackers = shard_trackers(shards, tracker, **overrides)
    merged: list[TracksArray] = []
    per_shard: dict[str, list[TracksArray]] = {s.name: [] for s in shards}
    for step in steps:
        parts = {s.name: trackers[s.name].update(step.select(s.tracks_boxes(step.boxes)))
                 for s in shards}
        for name, part in parts.items():
            per_shard[name].append(part)
        merged.append(merger.update(parts, step.stamp_ns))
    return ShardedRun(merged, per_shard, merger.links, merger.conflicts)


@dataclass(frozen=True)
class SeamReport:
    """Truth vehicles crossing the seams.

    Attributes:
        crossings: seam crossings by truth vehicles.
        tracked: of those, tracked on both sides (a track matched within the window).
        kept: of those, with the same track id on both sides.
        broken_at: ``(truth id, seam x ft)`` of each tracked crossing that changed id.
    """

    crossings: int
    tracked: int
    kept: int
    broken_at: frozenset[tuple[int, float]] = frozenset()

    @property
    def broken(self) -> int:
        return self.tracked - self.kept


def _matches(truth: TracksArray, tracks: TracksArray) -> np.ndarray:
    """(T,) int64 id of the track matched to each truth vehicle (0: none)."""
    out = np.zeros(len(truth), np.int64)
    if not (len(truth) and len(tracks)):
        return out
    tc = box_centres(truth.x, truth.length, truth.direction)
    kc = box_centres(tracks.x, tracks.length, tracks.direction)
    dx = np.abs(tc[:, None] - kc[None, :]) / MATCH_GATE_X_FT
    dy = np.abs(truth.y[:, None].astype(np.float64) - tracks.y[None, :]) / MATCH_GATE_Y_FT
    ok = (dx <= 1) & (dy <= 1) & (truth.direction[:, None] == tracks.direction[None, :])
    i, j = np.nonzero(ok)
    r, c = sparse_assignment(i, j, (dx**2 + dy**2)[i, j], len(truth), len(tracks))
    out[r] = tracks.ids[c].astype(np.int64)
    return out


def seam_crossings(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                   shards: Sequence[Shard], window_ft: float = SEAM_WINDOW_FT) -> SeamReport:
    """Count the truth vehicles crossing the shards' seams and whether their track keeps
    its id: the last id matched within ``window_ft`` before the seam against the first
    after it (tracks paired with the truth by stamp)."""
    by_stamp = {int(t.stamp_ns): t for t in tracks}
    cols: list[list[np.ndarray]] = [[], [], [], [], []]
    for t in truth:
        paired = by_stamp.get(int(t.stamp_ns))
        matched = _matches(t, paired) if paired is not None else np.zeros(len(t), np.int64)
        for col, v in zip(cols, (t.ids.astype(np.int64), np.full(len(t), int(t.stamp_ns)),
                                 box_centres(t.x, t.length, t.direction),
                                 t.direction.astype(np.int64), matched), strict=True):
            col.append(v)
    if not cols[0]:
        return SeamReport(0, 0, 0)
    vid, stamp, centre, direction, matched = (np.concatenate(c) for c in cols)
    order = np.lexsort((stamp, vid))
    vid, centre, direction, matched = vid[order], centre[order], direction[order], \
        matched[order]
    crossings = tracked = kept = 0
    broken: set[tuple[int, float]] = set()
    for d, x in seams(shards):
        side = centre >= x
        near = np.abs(centre - x) <= window_ft
        turn = np.flatnonzero((vid[1:] == vid[:-1]) & (side[1:] != side[:-1])
                              & (direction[1:] == d)) + 1
        seen = near & (matched > 0)
        first = np.searchsorted(vid, vid[turn], side="left")     # each vehicle's rows
        last = np.searchsorted(vid, vid[turn], side="right")
        for k, lo, hi in zip(turn, first, last, strict=True):
            before = lo + np.flatnonzero(seen[lo:k])
            after = k + np.flatnonzero(seen[k:hi])
            crossings += 1
            if len(before) and len(after):
                tracked += 1
                same = matched[before[-1]] == matched[after[0]]
                kept += int(same)
                if not same:
                    broken.add((int(vid[k]), float(x)))
    return SeamReport(crossings, tracked, kept, frozenset(broken))

"""Tracker shards: tiling, box selection, the merger's hand-off, and the sharded run against
the single tracker on the default scenario."""

from __future__ import annotations

import math

import numpy as np
import pytest

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray
from i24_msgs_py.errors import ConfigError
from i24_track.evaluate import evaluate_tracks, roadway_sequence
from i24_track.shard_merge import MergeConfig, ShardMerger
from i24_track.sharded import seam_crossings, track_sharded
from i24_track.shards import ID_BLOCK, Shard, check_shards, seams
from i24_track.trackers import make_tracker

from .conftest import ScenarioRun

INF = math.inf
TWO = [Shard("lo", 0, 0, -INF, 0.0, 400.0), Shard("hi", 1, 0, 0.0, INF, 400.0)]


def _tracks(stamp: int, ids: list[int], centre: list[float], direction: int = 1,
            y: float = 6.0) -> TracksArray:
    n = len(ids)
    length = np.full(n, 16.0)
    return TracksArray(stamp_ns=stamp, ids=np.array(ids, np.uint64),
                       x=np.array(centre) - direction * length / 2, y=np.full(n, y),
                       length=length, width=np.full(n, 6.0), height=np.full(n, 5.0),
                       speed=np.full(n, 90.0 * direction), direction=np.full(n, direction),
                       classes=np.zeros(n), confidences=np.ones(n), status=np.ones(n))


@pytest.mark.parametrize(("shards", "message"), [
    ([Shard("a", 0, 0, -INF, 0.0), Shard("b", 1, 0, 10.0, INF)],
     "(eb): a gap between 'a' (ends 0.0 ft) and 'b' (starts 10.0 ft)"),
    ([Shard("a", 0, 0, -INF, 10.0), Shard("b", 1, 0, 0.0, INF)], "an overlap of core ranges"),
    ([Shard("a", 0, 1)], "no shard tracks wb"),
    ([Shard("a", 0, 0, 5.0, INF)], "'a' starts at x = 5.0 ft; the first must start at -inf"),
    ([Shard("a", 0, 1), Shard("a", 1, -1)], "name used twice: a"),
    ([Shard("a", 0, 1), Shard("b", 0, -1)], "index used twice: 0"),
])
def test_shards_that_do_not_tile_the_road_are_refused(shards: list[Shard],
                                                      message: str) -> None:
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        check_shards(shards)


def test_a_shard_takes_its_direction_and_range_widened_by_the_overlap() -> None:
    shard = Shard("mid", 2, 1, 1000.0, 2000.0, 100.0)
    assert shard.id_start == 2 * ID_BLOCK + 1
    assert shard.tracked_range == (900.0, 2100.0)
    # back-bottom-centre x; EB boxes extend forward, so centres are x + 8
    boxes = RoadwayBoxesArray(stamp_ns=0, x=[880.0, 895.0, 2085.0, 2095.0, 1500.0],
                              y=[6.0] * 5, length=[16.0] * 5, width=[6.0] * 5,
                              height=[5.0] * 5, direction=[1, 1, 1, 1, -1],
                              classes=[0] * 5, confidences=[1.0] * 5,
                              camera_ids=["P01C01"] * 5)
    assert shard.tracks_boxes(boxes).tolist() == [False, True, True, False, False]
    owns = shard.owns(np.array([999.9, 1000.0, 1999.9, 2000.0]), np.array([1, 1, 1, 1]))
    assert owns.tolist() == [False, True, True, False]
    assert seams([Shard("a", 0, 1, -INF, 5.0), Shard("b", 1, 1, 5.0, INF),
                  Shard("w", 2, -1)]) == [(1, 5.0)]


def test_a_vehicle_crossing_the_seam_keeps_the_first_shards_id_both_ways() -> None:
    merger = ShardMerger(TWO)
    eb_lo, eb_hi, wb_hi, wb_lo = 7, ID_BLOCK + 3, ID_BLOCK + 9, 11
    for k in range(101):
        eb, wb = -500.0 + 10 * k, 500.0 - 10 * k       # 10 ft per step each way
        parts = {"lo": [], "hi": []}                   # (id, centre, direction)
        for c, d, lo_id, hi_id in ((eb, 1, eb_lo, eb_hi), (wb, -1, wb_lo, wb_hi)):
            if c < 400:
                parts["lo"].append((lo_id, c, d))
            if c >= -400:
                parts["hi"].append((hi_id, c, d))
        arrays = {n: TracksArray.trusted(**_merge([_tracks(k, [i], [c], d, 6.0 * d)
                                                   for i, c, d in rows], k))
                  for n, rows in parts.items()}
        out = merger.update(arrays, k)
        assert sorted(out.ids.tolist()) == sorted([eb_lo, wb_hi]), k
    assert merger.links == 2 and merger.conflicts == 0 and merger.duplicates == 0


def _merge(parts: list[TracksArray], stamp: int) -> dict[str, object]:
    cols = {c.name: np.concatenate([getattr(p, c.name) for p in parts]
                                   or [np.zeros(0, c.dtype)]).astype(c.dtype)
            for c in TracksArray.COLUMNS}
    return {"stamp_ns": stamp, **cols}


def test_a_missed_message_keeps_the_hand_off() -> None:
    merger = ShardMerger(TWO, MergeConfig(forget_after_steps=5))
    merger.update({"lo": _tracks(0, [1], [-50.0]), "hi": _tracks(0, [ID_BLOCK + 1], [-50.0])})
    merger.update({"lo": _tracks(1, [1], [-40.0])})                  # hi's message missed
    out = merger.update({"lo": _tracks(2, [1], [5.0]), "hi": _tracks(2, [ID_BLOCK + 1], [5.0])})
    assert out.ids.tolist() == [1]


def test_two_published_ids_are_never_merged_and_never_published_twice() -> None:
    merger = ShardMerger(TWO)
    # each shard published its own track of one vehicle before they came together
    merger.update({"lo": _tracks(0, [1], [-300.0]), "hi": _tracks(0, [ID_BLOCK + 1], [300.0])})
    out = merger.update({"lo": _tracks(1, [1], [-2.0]), "hi": _tracks(1, [ID_BLOCK + 1], [-1.0])})
    assert len(out) == 1 and merger.conflicts == 1 and merger.links == 0


def test_tracks_of_an_unknown_shard_are_refused() -> None:
    with pytest.raises(ConfigError, match="unknown shard"):
        ShardMerger(TWO).update({"middle": _tracks(0, [1], [0.0])})


def test_two_and_three_segment_shards_score_as_the_single_tracker(
        default_run: ScenarioRun) -> None:
    """Regression pin (default scenario, seed 0): the merged shards' HOTA within 0.01 of
    one tracker's, and no seam breaks an id the single tracker keeps."""
    single_tracker = make_tracker("bytetrack_l2", record=False)
    single = [single_tracker.update(s) for s in default_run.frames]
    hota = evaluate_tracks(roadway_sequence(default_run.truth, single,
                                            default_run.covered)).hota
    lo, hi = default_run.covered
    for n in (2, 3):
        edges = [-INF, *(lo + k * (hi - lo) / n for k in range(1, n)), INF]
        shards = [Shard(f"s{k}", k, 0, edges[k], edges[k + 1]) for k in range(n)]
        run = track_sharded(default_run.frames, shards)   # type: ignore[arg-type]
        merged = evaluate_tracks(roadway_sequence(default_run.truth, run.merged,
                                                  default_run.covered)).hota
        assert abs(merged - hota) <= 0.01
        seam = seam_crossings(default_run.truth, run.merged, shards)
        alone = seam_crossings(default_run.truth, single, shards)
        assert seam.tracked >= 150 * (n - 1)
        assert seam.broken_at <= alone.broken_at, (n, seam, alone)
        ids = np.concatenate([t.ids for t in run.merged if len(t)])
        assert ids.max() < n * ID_BLOCK
        assert all(len(np.unique(t.ids)) == len(t) for t in run.merged)

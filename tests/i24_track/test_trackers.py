"""The six trackers on tiny scenes with hand-computed outcomes, and their configuration."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray, TrackStatus
from i24_msgs_py.errors import ConfigError, I24Error
from i24_track.assignment import sparse_assignment
from i24_track.nms import nms
from i24_track.trackers import TRACKER_NAMES, make_tracker, tracker_config
from i24_track.trackers.config import load_tracker_config

S = 100_000_000  # 0.1 s in ns


def boxes(stamp: int, x: list[float], y: list[float], conf: list[float],
          direction: list[int] | None = None, length: float = 15.0) -> RoadwayBoxesArray:
    n = len(x)
    return RoadwayBoxesArray(
        stamp_ns=stamp, x=x, y=y, length=[length] * n, width=[6.0] * n, height=[5.0] * n,
        direction=direction or [1] * n, classes=[0] * n, confidences=conf,
        camera_ids=np.array(["C"] * n, dtype=object))



def names(status: np.ndarray) -> list[str]:
    """Track statuses by name (``TrackStatus``), not by their wire values."""
    return [TrackStatus(int(v)).name for v in status]

def test_every_tracker_has_a_config_from_table_3() -> None:
    for name in TRACKER_NAMES:
        assert tracker_config(name).name == name
    assert tracker_config("bytetrack_l2").max_distance_ft == 10.0
    assert tracker_config("bytetrack_l2").high == 0.4
    assert tracker_config("sort").min_confidence == 0.5
    assert tracker_config("iout").motion == "none"
    with pytest.raises(I24Error, match="unknown tracker 'deepsort'"):
        tracker_config("deepsort")
    with pytest.raises(I24Error, match=r"tracker sort\.max_speed: unknown key"):
        tracker_config("sort", max_speed=3)
    with pytest.raises(I24Error, match="metric must be one of"):
        tracker_config("sort", metric="mahalanobis")
    with pytest.raises(I24Error, match=r"tracker bytetrack_l2\.overlap_match: expected bool"):
        tracker_config("bytetrack_l2", overlap_match="no")
    with pytest.raises(I24Error, match=r"tracker sort\.duplicate_iou: must be in \[0, 1\]"):
        tracker_config("sort", duplicate_iou=1.5)
    with pytest.raises(I24Error, match=r"tracker sort\.min_hits: expected int, got 2\.5"):
        tracker_config("sort", min_hits=2.5)          # the untyped loader took this


def test_a_preset_file_is_typed_by_its_fields(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nmin_hits: 3\nmax_age_s: 4\n")
    cfg = load_tracker_config(path)
    assert (cfg.min_hits, cfg.max_age_s) == (3, 4.0) and isinstance(cfg.max_age_s, float)
    for text, message in (("min_hits: two\n", r"mine\.yaml: min_hits: expected int"),
                          ("nms_iou: 2\n", r"mine\.yaml: .*nms_iou: must be in \[0, 1\]"),
                          ("gate: 3\n", r"mine\.yaml: gate: unknown key")):
        path.write_text(text)
        with pytest.raises(ConfigError, match=message):
            load_tracker_config(path)


@pytest.mark.parametrize("name", ["sort", "kiou", "bytetrack_l2", "bytetrack_iou"])
def test_birth_needs_a_confirming_match(name: str) -> None:
    trk = make_tracker(name, ids=itertools.count(100), min_length=1)
    assert len(trk.update(boxes(0, [0.0], [20.0], [0.9]))) == 0        # tentative
    out = trk.update(boxes(S, [11.0], [20.0], [0.9]))                   # 110 ft/s
    assert out.ids.tolist() == [100]
    assert out.x[0] == pytest.approx(11.0, abs=1.0)
    assert [t.id for t in trk.finish()] == [100]


def test_iout_has_no_motion_model() -> None:
    # A car at 110 ft/s: 11 ft per step.  IoU with the last box stays 4/26 > 0.1, so IOUT
    # follows it; at 14 ft per step the overlap is 1 ft (IoU 1/29 < 0.1) and it loses it.
    slow, fast = make_tracker("iout", min_length=1), make_tracker("iout", min_length=1)
    for k in range(4):
        slow.update(boxes(k * S, [11.0 * k], [20.0], [0.9]))
        fast.update(boxes(k * S, [14.0 * k], [20.0], [0.9]))
    assert len(slow.finish()) == 1
    assert len(fast.finish()) == 0  # every box a new tentative track, none confirmed


def test_byte_low_score_boxes_continue_but_never_start_tracks() -> None:
    trk = make_tracker("bytetrack_l2", min_length=1)
    trk.update(boxes(0, [0.0], [20.0], [0.9]))
    trk.update(boxes(S, [11.0], [20.0], [0.9]))
    out = trk.update(boxes(2 * S, [22.0, 500.0], [20.0, 20.0], [0.2, 0.2]))
    assert out.ids.tolist() == [0] and names(out.status) == ["CONFIRMED"]   # stage 2
    assert len(trk.track_ids) == 1                                      # no birth from low
    sort = make_tracker("sort", min_length=1)                           # sort drops < 0.5
    sort.update(boxes(0, [0.0], [20.0], [0.9]))
    sort.update(boxes(S, [11.0], [20.0], [0.9]))
    assert names(sort.update(boxes(2 * S, [22.0], [20.0], [0.2])).status) == ["LOST"]


def test_byte_second_stage_takes_scores_above_the_low_bound() -> None:
    # ByteTrack's second stage: 0.1 < score < tau_high; a box at 0.08 (above sigma_high
    # 0.01, so not dropped) continues nothing
    def run(conf: float) -> list[str]:
        trk = make_tracker("bytetrack_l2", min_length=1)
        trk.update(boxes(0, [0.0], [20.0], [0.9]))
        trk.update(boxes(S, [11.0], [20.0], [0.9]))
        return names(trk.update(boxes(2 * S, [22.0], [20.0], [conf])).status)
    assert run(0.12) == ["CONFIRMED"]
    assert run(0.08) == ["LOST"]
    with pytest.raises(I24Error, match=r"low: must be in \[0, 1\]"):
        tracker_config("bytetrack_l2", low=-0.1)
    with pytest.raises(I24Error, match="low must be below high"):
        tracker_config("bytetrack_l2", low=0.5)
    assert tracker_config("sort", low=0.5).low == 0.5      # single-stage: not used


def test_byte_low_score_boxes_do_not_revive_lost_tracks() -> None:
    # ByteTrack's second stage takes only tracks tracked in the last step (r_tracked_stracks)
    def run(conf: float) -> list[str]:
        trk = make_tracker("bytetrack_l2", min_length=1)
        trk.update(boxes(0, [0.0], [20.0], [0.9]))
        trk.update(boxes(S, [11.0], [20.0], [0.9]))
        trk.update(boxes(2 * S, [], [], []))                               # lost
        return names(trk.update(boxes(3 * S, [33.0], [20.0], [conf])).status)
    assert run(0.2) == ["LOST"]       # a weak box does not bring it back
    assert run(0.9) == ["CONFIRMED"]  # a confident one does (stage 1 includes lost tracks)


def test_gate_and_direction() -> None:
    trk = make_tracker("bytetrack_l2", min_length=1)
    trk.update(boxes(0, [0.0], [20.0], [0.9]))
    trk.update(boxes(S, [11.0], [20.0], [0.9]))
    # 30 ft off the prediction, and an opposite-direction box at the right place
    out = trk.update(boxes(2 * S, [52.0, 22.0], [20.0, 20.0], [0.9, 0.9], [1, -1]))
    assert names(out.status) == ["LOST"]                                 # coasting


def test_track_ends_after_t_max() -> None:
    trk = make_tracker("bytetrack_l2", max_age_s=0.5, min_length=1)
    trk.update(boxes(0, [0.0], [20.0], [0.9]))
    trk.update(boxes(S, [11.0], [20.0], [0.9]))
    for k in range(2, 7):
        trk.update(boxes(k * S, [], [], []))                            # a silent camera
    assert len(trk.current(6 * S)) == 1                                 # 0.5 s: alive
    trk.update(boxes(7 * S, [], [], []))
    assert len(trk.current(7 * S)) == 0 and len(trk.finish()) == 1


@pytest.mark.parametrize("blend", [0.0, 0.3])
def test_a_coasting_track_slows_with_its_lane(blend: float) -> None:
    """Two cars 60 ft apart in one lane at 100 ft/s; the lane stops (the leader's boxes
    stand still) while the follower goes unseen: its speed moves ``blend`` of the way to
    the leader's each step, so it coasts into the queue instead of through it."""
    trk = make_tracker("sort", coast_speed_blend=blend, min_length=1)
    for k in range(10):
        trk.update(boxes(k * S, [200.0 + 10.0 * k, 140.0 + 10.0 * k], [6.0, 6.0],
                         [0.9, 0.9]))
    for k in range(10, 16):                    # the leader stops; the follower is missed
        trk.update(boxes(k * S, [290.0], [6.0], [0.9]))
    speeds = dict(zip(trk.track_ids.tolist(), trk.tracks.x[:, 5].tolist(), strict=True))
    leader, follower = speeds[0], speeds[1]
    if blend == 0:
        assert follower == pytest.approx(100.0, abs=2.0)    # runs on at its last speed
    else:
        assert leader < 60.0 and follower < 0.5 * 100.0 + 0.5 * leader
        assert follower == pytest.approx(leader + (100.0 - leader) * 0.7 ** 6, abs=15.0)


def test_min_length_filters_short_tracks() -> None:
    trk = make_tracker("bytetrack_iou")  # min_length 10 (the authors' setting)
    for k in range(5):
        trk.update(boxes(k * S, [11.0 * k], [20.0], [0.9]))
    assert trk.finish() == []


def test_bad_input_is_dropped_and_counted() -> None:
    trk = make_tracker("bytetrack_l2")
    trk.update(boxes(5 * S, [0.0, np.nan, 5.0, 9.0], [20.0, 20.0, 40.0, -30.0],
                     [0.9, 0.9, 0.005, 0.9], [1, 1, 1, -1]))
    bad = RoadwayBoxesArray(stamp_ns=6 * S, x=[0.0], y=[20.0], length=[-3.0], width=[6.0],
                            height=[5.0], direction=[1], classes=[0], confidences=[0.9],
                            camera_ids=np.array(["C"], dtype=object))
    trk.update(bad)
    trk.update(boxes(4 * S, [0.0], [20.0], [0.9]))                      # out of order
    assert trk.dropped == {"nonfinite": 1, "low_confidence": 1, "bad_size": 1,
                           "out_of_order": 1}


def test_oracle_takes_truth_identities() -> None:
    truth = [TracksArray(stamp_ns=k * S, ids=[7, 9], x=[11.0 * k, 100.0], y=[20.0, 32.0],
                         length=[15, 15], width=[6, 6], height=[5, 5], speed=[110, 0],
                         direction=[1, 1], classes=[0, 0], confidences=[1, 1], status=[1, 1])
             for k in range(3)]
    oracle = make_tracker("oracle", truth=truth, min_length=1)
    out = oracle.update(boxes(S, [100.5, 11.5, 500.0], [32.0, 20.0, 20.0], [0.9, 0.9, 0.9]))
    assert out.ids.tolist() == [9, 7] and oracle.dropped["unmatched"] == 1
    with pytest.raises(I24Error, match="needs the truth"):
        make_tracker("oracle")


def test_nms_and_sparse_assignment() -> None:
    b = boxes(0, [0.0, 1.0, 40.0], [20.0, 20.3, 20.0], [0.8, 0.9, 0.7])
    assert nms(b.x, b.y, b.length, b.width, b.direction, b.confidences, 0.1).tolist() == [1, 2]
    # two tracks competing for one box; hungarian gives the pair count, greedy the cheapest
    i, j, c = np.array([0, 0, 1]), np.array([0, 1, 0]), np.array([1.0, 3.0, 1.5])
    rows, cols = sparse_assignment(i, j, c, 2, 2)
    assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 1), (1, 0)]   # 3 + 1.5
    rows, cols = sparse_assignment(i, j, c, 2, 2, "greedy")
    assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == [(0, 0)]           # 1 first


def test_reorder_buffer_releases_complete_stamps_at_once() -> None:
    from i24_track.reorder import ReorderBuffer

    buf = ReorderBuffer(window_ns=5 * S, expected=2)
    assert buf.push(boxes(0, [1.0], [20.0], [0.9])) == []
    out = buf.push(boxes(0, [9.0], [20.0], [0.9]))             # second camera: complete
    assert [len(o) for o in out] == [2]
    assert buf.push(boxes(2 * S, [1.0], [20.0], [0.9])) == []   # incomplete: wait
    assert buf.push(boxes(S, [1.0], [20.0], [0.9])) == []       # an older stamp arrives
    assert [o.stamp_ns for o in buf.push(boxes(8 * S, [], [], []))] == [S, 2 * S]  # window
    assert buf.incomplete == 2                   # each went with one camera of two
    assert buf.push(boxes(0, [], [], [])) == [] and buf.late == 1


def test_reorder_buffer_learns_the_camera_count() -> None:
    from i24_track.reorder import LEARN_STEPS, ReorderBuffer

    buf = ReorderBuffer(window_ns=3 * S)
    released = []
    for k in range(LEARN_STEPS + 10):
        for _ in range(3):  # three cameras per stamp, all on time
            released += buf.push(boxes(k * S, [1.0], [20.0], [0.9]))
    assert all(len(r) == 3 for r in released) and buf.late == buf.incomplete == 0
    # learned: the last stamps left without waiting for the window
    assert released[-1].stamp_ns == (LEARN_STEPS + 9) * S


def test_median_sizes_per_track() -> None:
    from i24_track.evaluate import median_sizes

    def frame(k: int, lengths: list[float]) -> TracksArray:
        n = len(lengths)
        return TracksArray(stamp_ns=k, ids=list(range(n)), x=[0.0] * n, y=[20.0] * n,
                           length=lengths, width=[6.0] * n, height=[5.0] * n, speed=[0.0] * n,
                           direction=[1] * n, classes=[0] * n, confidences=[1.0] * n,
                           status=[1] * n)

    out = median_sizes([frame(0, [10.0, 30.0]), frame(1, [14.0, 31.0]), frame(2, [90.0])])
    assert [f.length.tolist() for f in out] == [[14.0, 30.5], [14.0, 30.5], [14.0]]

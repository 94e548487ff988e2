"""The offline path streamed (#15): steps made a window at a time equal the steps of every
message projected alone and grouped; frames written while the tracker runs equal the
frames of its finished trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import TRACKS_TOPIC, TRUTH_TOPIC, boxes_topic
from i24_track.batch import run_tracker, track_to_bags
from i24_track.eval_inputs import load_tracks
from i24_track.eval_stream import frame_pairs, stream_frames, stream_size_table, stream_time_range
from i24_track.evaluate import score_tracks, stream_evaluation
from i24_track.frame_stream import REJOIN_S, FrameStream
from i24_track.metrics.sizes import median_size_table
from i24_track.projection import ProjectionStats, TimedCalibration, project_image_frames
from i24_track.step import group_steps
from i24_track.stream_steps import stream_image_steps
from i24_track.trackers import TRACKER_NAMES, make_tracker
from i24_track.trajectories import to_frames

_FIELDS = ("x", "y", "length", "width", "height", "direction", "classes", "confidences",
           "camera_ids")


def _reference_steps(bag, cal: Calibration, step_s: float):
    """The definition: every message projected on its own, then grouped."""
    reader = BagReader(bag)
    frames = [project_image_frames([b], cal)[0]
              for _, b in reader.arrays([boxes_topic(c) for c in cal.camera_ids])]
    return group_steps(frames, int(round(step_s * 1e9)))


@pytest.mark.parametrize(("step_s", "window"), [(0.0, 500), (0.25, 1_000), (0.0, 100_000)])
def test_streamed_steps_equal_grouped_messages(default_run, step_s, window):
    cal = Calibration.load(default_run.bag / "calibration")
    timed = TimedCalibration(cal, HomographyStore.with_reference(cal))
    stats = ProjectionStats()
    streamed = list(stream_image_steps(BagReader(default_run.bag),
                                       [boxes_topic(c) for c in cal.camera_ids], timed,
                                       stats, step_s, window=window))
    reference = _reference_steps(default_run.bag, cal, step_s)
    assert len(streamed) == len(reference) == (600 if step_s == 0 else 240)
    for a, b in zip(streamed, reference, strict=True):
        assert a.stamp_ns == b.stamp_ns
        np.testing.assert_array_equal(a.box_stamps_ns, b.box_stamps_ns)
        for name in _FIELDS:
            np.testing.assert_array_equal(getattr(a.boxes, name), getattr(b.boxes, name))
    assert stats.boxes_in == sum(len(b) for _, b in BagReader(default_run.bag).arrays(
        [boxes_topic(c) for c in cal.camera_ids]))


@pytest.mark.parametrize("name", TRACKER_NAMES)
def test_frame_stream_equals_finished_trajectories(default_run, name):
    steps = default_run.frames
    tracker = make_tracker(name, truth=default_run.truth)
    whole = to_frames(run_tracker(tracker, steps), [s.stamp_ns for s in steps])
    tracker = make_tracker(name, truth=default_run.truth)
    stream = FrameStream(tracker.log, tracker.config.min_length, drain_every=37,
                         rejoin_s=REJOIN_S if name == "oracle" else 0.0)
    streamed, held = [], 0
    for step in steps:
        current = tracker.update(step)
        streamed += stream.step(step.stamp_ns, current.ids.tolist())
        held = max(held, len(stream._pending["seg"]))
    tracker.finish()
    streamed += stream.finish()
    assert [f.stamp_ns for f in streamed] == [f.stamp_ns for f in whole]
    rows = sum(len(f) for f in whole)
    assert rows > 100_000
    if name != "oracle":   # drained as it goes (the Oracle holds its ids' last minute)
        assert held < 0.15 * rows   # 37 steps between drains are 6 % of the run
    for a, b in zip(streamed, whole, strict=True):
        for field in ("ids", "x", "y", "length", "width", "height", "speed", "direction",
                      "status"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_lockstep_trackers_write_their_bags(default_run, tmp_path):
    names = ["sort", "bytetrack_l2"]
    outs = {n: tmp_path / n for n in names}
    runs = track_to_bags({n: make_tracker(n) for n in names}, default_run.frames, outs)
    for n in names:
        alone = to_frames(run_tracker(make_tracker(n), default_run.frames),
                          [s.stamp_ns for s in default_run.frames])
        written = load_tracks(outs[n]).frames
        assert len(written) == len(alone) == 600
        assert all(np.array_equal(a.x, b.x) for a, b in zip(written, alone, strict=True))
        assert runs[n].boxes == sum(len(s) for s in default_run.frames)
        assert runs[n].ids == len({int(i) for f in alone for i in f.ids})


@pytest.mark.parametrize("chunk", [7, 3000])
def test_one_pass_median_sizes_equal_the_whole_sequence(default_run, chunk):
    tracks = to_frames(run_tracker(make_tracker("sort"), default_run.frames),
                       [s.stamp_ns for s in default_run.frames])
    table = stream_size_table(iter(tracks), chunk=chunk)
    reference = median_size_table(tracks)
    np.testing.assert_array_equal(table.ids, reference.ids)
    for name in ("length", "width", "height"):
        np.testing.assert_array_equal(getattr(table, name), getattr(reference, name))


def test_streamed_evaluation_of_bags_equals_the_lists(default_run, tmp_path):
    out = tmp_path / "sort"
    track_to_bags({"sort": make_tracker("sort")}, default_run.frames, {"sort": out})
    tracks = load_tracks(out).frames
    span = (default_run.truth[0].stamp_ns, default_run.truth[-1].stamp_ns)
    pairs = frame_pairs(lambda: stream_frames(default_run.bag, TRUTH_TOPIC, check=False),
                        lambda: stream_frames(out, TRACKS_TOPIC), span)
    streamed = stream_evaluation(pairs, default_run.covered,
                                 tracker_sizes=stream_size_table(stream_frames(
                                     out, TRACKS_TOPIC))).scores
    assert streamed == score_tracks(default_run.truth, tracks, default_run.covered)
    assert stream_time_range(default_run.bag, TRUTH_TOPIC) == span

"""Tracker steps over unsynchronized cameras: binning, reordering, per-box-stamp prediction."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_track.reorder import ReorderBuffer
from i24_track.step import Step, group_steps, step_key
from i24_track.trackers import make_tracker

MS = 1_000_000
STEP = 100 * MS


def camera_boxes(stamp: int, x: np.ndarray, camera: str, length: float = 15.0
                 ) -> RoadwayBoxesArray:
    n = len(x)
    return RoadwayBoxesArray(
        stamp_ns=stamp, x=x, y=np.full(n, 18.0), length=np.full(n, length),
        width=np.full(n, 6.0), height=np.full(n, 5.0), direction=np.ones(n),
        classes=np.zeros(n), confidences=np.full(n, 0.9),
        camera_ids=np.full(n, camera, dtype=object))


def test_step_keeps_each_box_stamp() -> None:
    a = camera_boxes(0, np.array([1.0, 2.0]), "A")
    b = camera_boxes(33 * MS, np.array([3.0]), "B")
    step = Step.of([a, b])
    assert step.stamp_ns == 33 * MS and len(step) == 3
    assert step.box_stamps_ns.tolist() == [0, 0, 33 * MS]
    assert step.lag_s() == pytest.approx([0.033, 0.033, 0.0])
    assert step.select(np.array([False, True, True])).box_stamps_ns.tolist() == [0, 33 * MS]
    with pytest.raises(ValueError, match="newer than the step"):
        Step(a, np.array([0, 5 * STEP]))


def test_group_steps_bins_on_the_clock() -> None:
    msgs = [camera_boxes(t, np.array([0.0]), c) for t, c in
            [(0, "A"), (33 * MS, "B"), (66 * MS, "C"), (100 * MS, "A"), (133 * MS, "B")]]
    assert [len(s) for s in group_steps(msgs, STEP)] == [3, 2]
    assert [s.stamp_ns for s in group_steps(msgs, STEP)] == [66 * MS, 133 * MS]
    assert len(group_steps(msgs, 0)) == 5                     # 0: equal stamps only
    assert step_key(199 * MS, STEP) == 100 * MS and step_key(7, 0) == 7


def test_reorder_buffer_releases_bins() -> None:
    buf = ReorderBuffer(window_ns=50 * MS, expected=3, step_ns=STEP)
    assert buf.push(camera_boxes(0, np.array([0.0]), "A")) == []
    assert buf.push(camera_boxes(33 * MS, np.array([0.0]), "B")) == []
    out = buf.push(camera_boxes(66 * MS, np.array([0.0]), "C"))   # three cameras: complete
    assert [s.box_stamps_ns.tolist() for s in out] == [[0, 33 * MS, 66 * MS]]
    assert buf.push(camera_boxes(120 * MS, np.array([0.0]), "A")) == []
    # the bin [100, 200) ms waits until a stamp 50 ms past its end
    assert buf.push(camera_boxes(240 * MS, np.array([0.0]), "B")) == []
    assert [s.stamp_ns for s in buf.push(camera_boxes(250 * MS, np.array([0.0]), "C"))] \
        == [120 * MS]
    assert buf.push(camera_boxes(90 * MS, np.array([0.0]), "B")) == [] and buf.late == 1


def unsynchronized_scene(seconds: float = 6.0) -> tuple[list[RoadwayBoxesArray], np.ndarray,
                                                         np.ndarray]:
    """Ten cars at 100 ft/s in one lane, 60 ft apart, seen by three cameras with
    overlapping views whose frame clocks are 0, 33 and 66 ms apart.  Returns the per-camera
    messages (in stamp order), each car's start x and the speed."""
    x0 = -np.arange(10) * 60.0
    speed = 100.0
    views = {"A": (0.0, 260.0, 0), "B": (240.0, 500.0, 33 * MS), "C": (480.0, 740.0, 66 * MS)}
    messages = []
    for k in range(int(seconds * 10)):
        for cam, (lo, hi, offset) in views.items():
            stamp = k * STEP + offset
            x = x0 + speed * stamp / 1e9
            messages.append(camera_boxes(stamp, x[(x >= lo) & (x < hi)], cam))
    messages.sort(key=lambda m: m.stamp_ns)
    return messages, x0, np.array(speed)


def position_error(trajectories: list, x0: np.ndarray, speed: float) -> float:
    """Mean |x - truth| of every recorded state, each car found by its start."""
    errors = []
    for t in trajectories:
        stamps = np.asarray(t.stamps) / 1e9
        x = np.asarray(t.states)[:, 0]
        car = np.argmin(np.abs(x[0] - speed * stamps[0] - x0))
        errors.append(np.abs(x - (x0[car] + speed * stamps)))
    return float(np.concatenate(errors).mean())


def test_boxes_meet_tracks_at_their_own_stamps() -> None:
    messages, x0, speed = unsynchronized_scene()
    steps = group_steps(messages, STEP)
    tracker = make_tracker("bytetrack_l2", min_length=5)
    for s in steps:
        tracker.update(s)
    own = tracker.finish()
    # the same boxes, stamped with their step's stamp (what merging per step without
    # per-box stamps amounts to): camera A's boxes are then 6.6 ft behind their cars
    naive = make_tracker("bytetrack_l2", min_length=5)
    for s in steps:
        naive.update(s.boxes)
    flat = naive.finish()
    assert len(own) == 10                                      # one track per car
    assert position_error(own, x0, float(speed)) < 0.5
    assert position_error(flat, x0, float(speed)) > 2.0


def test_stepping_per_camera_message_starves_tentative_tracks() -> None:
    # One step per message: a car born in camera A's frame is absent from camera B's next
    # message, so its tentative track dies before the confirming match.
    messages, _, _ = unsynchronized_scene(3.0)
    per_message = make_tracker("bytetrack_l2", min_length=5)
    for m in messages:
        per_message.update(m)
    binned = make_tracker("bytetrack_l2", min_length=5)
    for s in group_steps(messages, STEP):
        binned.update(s)
    assert len(binned.finish()) > len(per_message.finish())


def test_synchronized_steps_equal_plain_containers() -> None:
    messages, _, _ = unsynchronized_scene(2.0)
    synced = [camera_boxes(m.stamp_ns // STEP * STEP, m.x, m.camera_ids[0] if len(m) else "A")
              for m in messages]
    a, b = make_tracker("sort", min_length=1), make_tracker("sort", min_length=1)
    for s in group_steps(synced, 0):
        a.update(s)
        b.update(s.boxes)
    ta, tb = a.finish(), b.finish()
    assert [t.stamps for t in ta] == [t.stamps for t in tb]
    assert np.allclose(np.concatenate([t.states for t in ta]),
                       np.concatenate([t.states for t in tb]))


def test_a_box_older_than_the_last_step_is_dropped() -> None:
    tracker = make_tracker("bytetrack_l2")
    tracker.update(camera_boxes(STEP, np.array([0.0]), "A"))
    late = Step.of([camera_boxes(50 * MS, np.array([5.0]), "B"),
                    camera_boxes(2 * STEP, np.array([10.0]), "A")])
    tracker.update(late)
    assert tracker.dropped == {"out_of_order": 1}

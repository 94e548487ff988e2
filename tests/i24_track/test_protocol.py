"""The App. 6.1 protocol: each rule has a test that fails if the rule is dropped."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.protocol import (
    GpsProtocol,
    clip_x,
    drop_unlabeled,
    eval_grid,
    interpolate_frames,
    prepare,
    score_gps,
    scored_range,
)

S = 1_000_000_000


def vehicles(t_s: np.ndarray, ids: list[int], x0: list[float], speed: float = 80.0,
             y: float = 6.0, size: tuple[float, float, float] = (15.0, 6.0, 5.0)
             ) -> list[TracksArray]:
    """Frames at ``t_s`` of vehicles moving at ``speed`` ft/s from ``x0`` at t = 0."""
    out = []
    for t in t_s:
        n = len(ids)
        out.append(TracksArray(
            stamp_ns=int(round(t * S)), ids=ids, x=np.array(x0) + speed * t,
            y=np.full(n, y), length=np.full(n, size[0]), width=np.full(n, size[1]),
            height=np.full(n, size[2]), speed=np.full(n, speed), direction=np.ones(n),
            classes=np.zeros(n), confidences=np.ones(n), status=np.ones(n)))
    return out


def test_grid_holds_the_multiples_of_the_step_in_range() -> None:
    grid = eval_grid(int(0.05 * S), int(0.42 * S))
    assert grid.tolist() == [int(0.1 * S), int(0.2 * S), int(0.3 * S), int(0.4 * S)]
    assert eval_grid(0, S, 0.5).tolist() == [0, S // 2, S]


def test_scored_range_is_the_intersection() -> None:
    assert scored_range((0, 10 * S), (2 * S, 20 * S)) == (2 * S, 10 * S)
    with pytest.raises(I24Error, match="do not overlap"):
        scored_range((0, S), (2 * S, 3 * S))


def test_interpolation_is_linear_within_each_span_only() -> None:
    frames = vehicles(np.array([0.0, 1.0]), [7], [100.0])           # 1 Hz samples
    grid = eval_grid(0, 2 * S)
    out = interpolate_frames(frames, grid)
    got = {f.stamp_ns: (f.x[0] if len(f) else None) for f in out}
    assert got[int(0.3 * S)] == pytest.approx(100.0 + 80.0 * 0.3, abs=1e-9)
    assert got[S] == pytest.approx(180.0)
    assert got[int(1.1 * S)] is None                                 # not extrapolated


def _perfect_tracks(t_s: np.ndarray, x0: list[float]) -> list[TracksArray]:
    return vehicles(t_s, list(range(100, 100 + len(x0))), x0)


def test_rule_gps_outside_the_x_range_is_not_scored() -> None:
    t = np.arange(0, 5.01, 0.1)
    truth = vehicles(t, [1, 2], [1000.0, 24_000.0])      # vehicle 2 beyond x = 23,000 ft
    tracks = _perfect_tracks(t, [1000.0])
    s, gt, _ = score_gps(truth, tracks, (0, 5 * S))
    assert s.recall == pytest.approx(1.0) and s.hota > 0.99
    assert all(len(f) == 1 for f in gt)
    unclipped, _, _ = score_gps(truth, tracks, (0, 5 * S), GpsProtocol(x_range=(0, 1e6)))
    assert unclipped.recall == pytest.approx(0.5, abs=0.01)


def test_rule_time_outside_the_detections_is_not_scored() -> None:
    t = np.arange(0, 10.01, 0.1)
    truth = vehicles(t, [1], [1000.0])
    tracks = _perfect_tracks(t[(t >= 2) & (t <= 6)], [1000.0])   # detections: 2..6 s
    s, gt, _ = score_gps(truth, tracks, (2 * S, 6 * S))
    assert s.recall == pytest.approx(1.0)
    assert gt[0].stamp_ns == 2 * S and gt[-1].stamp_ns == 6 * S
    whole, _, _ = score_gps(truth, tracks, (0, 10 * S))
    assert whole.recall < 0.5


def test_rule_interpolation_bridges_gps_gaps_and_other_clocks() -> None:
    truth = vehicles(np.array([0.0, 1.0, 2.5, 3.0]), [1], [500.0])     # a 1.5 s gap
    tracks = _perfect_tracks(np.arange(-0.07, 3.1, 0.1), [500.0])      # camera clock +30 ms
    s, _, _ = score_gps(truth, tracks, (0, 3 * S))
    assert s.recall == pytest.approx(1.0) and s.idsw == 0 and s.det_a > 0.97


def test_rule_one_median_size_per_tracklet() -> None:
    t = np.arange(0, 4.01, 0.1)
    truth = vehicles(t, [1], [800.0])
    tracks = _perfect_tracks(t, [800.0])
    # a few wild lengths: the median is unaffected, the per-step sizes are not
    tracks = [TracksArray(**{**f.__dict__, "length": f.length * (6.0 if k % 5 == 0 else 1.0)})
              for k, f in enumerate(tracks)]
    median, _, _ = score_gps(truth, tracks, (0, 4 * S))
    raw, _, _ = score_gps(truth, tracks, (0, 4 * S), GpsProtocol(median_size=False))
    assert median.det_a > 0.99 > raw.det_a


def test_rule_unlabeled_tracker_states_are_not_false_positives() -> None:
    t = np.arange(0, 3.01, 0.1)
    truth = vehicles(t, [1], [2000.0])                 # GPS: one instrumented vehicle
    tracks = _perfect_tracks(t, [2000.0, 3000.0, 4000.0])   # the tracker sees all traffic
    s, _, tr = score_gps(truth, tracks, (0, 3 * S))
    assert s.precision == pytest.approx(1.0) and s.mota > 0.99
    assert all(len(f) == 1 for f in tr)
    counted, _, _ = score_gps(truth, tracks, (0, 3 * S), GpsProtocol(unlabeled=False))
    assert counted.precision == pytest.approx(1 / 3, abs=0.01)


def test_a_tracker_that_stops_early_scores_misses_after_it() -> None:
    t = np.arange(0, 6.01, 0.1)
    truth = vehicles(t, [1, 2], [1000.0, 3000.0])
    full = _perfect_tracks(t, [1000.0, 3000.0])
    half = [f for f in full if f.stamp_ns <= 3 * S]
    s_full, _, _ = score_gps(truth, full, (0, 6 * S))
    s_half, _, _ = score_gps(truth, half, (0, 6 * S))
    assert s_full.hota > 0.99 and s_half.hota < 0.8 and s_half.recall == pytest.approx(0.5,
                                                                                      abs=0.02)


def test_id_switches_and_recall_per_object_are_reported() -> None:
    t = np.arange(0, 4.01, 0.1)
    truth = vehicles(t, [1, 2], [1000.0, 1500.0])
    first = vehicles(t[t < 2], [100, 200], [1000.0, 1500.0])
    second = vehicles(t[t >= 2], [300, 200], [1000.0, 1500.0])    # vehicle 1 changes id
    s, _, _ = score_gps(truth, first + second, (0, 4 * S))
    assert s.idsw == 1 and s.ids_per_gt == pytest.approx(1.5)
    assert s.recall_per_gt == pytest.approx(1.0)
    # vehicle 2 unmatched for the second half: its recall is ~0.5, the mean ~0.75
    s2, _, _ = score_gps(truth, first + [f.select(np.array([True, False])) for f in second],
                         (0, 4 * S))
    assert s2.recall_per_gt == pytest.approx(0.75, abs=0.03)


def test_pieces_are_usable_alone() -> None:
    t = np.arange(0, 1.01, 0.1)
    truth = vehicles(t, [1, 2], [100.0, 30_000.0])
    assert [len(f) for f in clip_x(truth, (0, 23_000))] == [1] * len(t)
    tracks = _perfect_tracks(t, [100.0, 5000.0])
    kept = drop_unlabeled(truth, tracks)
    assert [f.ids.tolist() for f in kept] == [[100]] * len(t)
    gt, tr = prepare(truth, tracks, (0, S))
    assert len(gt) == len(tr) == 11
    with pytest.raises(I24Error, match="step"):
        GpsProtocol(step_s=0)
    with pytest.raises(I24Error, match="x range"):
        GpsProtocol(x_range=(5.0, 1.0))

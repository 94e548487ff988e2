"""All six trackers on the default scenario (seed 0): orderings and pinned scores.

The pins fail on a drop of more than 0.02 (a rise is reported by failing too, so that a real
improvement updates the pin deliberately).  The detections are projected with the reference
homographies while the poles sway, which is what hurts ByteTrack-L2's 10-ft gate at camera
hand-offs (seed, Sec. 5); its overlap stage (a box the gate rejects but whose footprint
overlaps the track's by more than the NMS threshold) recovers most of that: HOTA 0.469 ->
0.511, level with SORT / KIOU (0.0007 below) and above them on MOTA and IDF1.  Coasting
tracks that slow with their lane (``coast_speed_blend``, #19) lift every Kalman tracker:
ByteTrack-L2 0.5109 -> 0.5183, SORT / KIOU 0.5116 -> 0.5187 (level: 0.0004 apart).  On the
shipped RetinaNet's detections of the same frames it is above them (bench_trackers_model.py).
"""

from __future__ import annotations

import pytest

from i24_track.batch import run_tracker
from i24_track.evaluate import TrackScores, score_tracks
from i24_track.trackers import TRACKER_NAMES, make_tracker
from i24_track.trajectories import to_frames

from .conftest import ScenarioRun

#: (HOTA, MOTA, IDF1) on the default scenario, seed 0, frames not rendered; one median
#: size per track (the seed's protocol, as ``i24-eval``).
PINS = {
    "sort": (0.5187, 0.8901, 0.7668),
    "iout": (0.2814, 0.6360, 0.3797),
    "kiou": (0.5187, 0.8901, 0.7668),
    "bytetrack_l2": (0.5183, 0.8904, 0.7742),
    "bytetrack_iou": (0.5213, 0.8934, 0.7760),
    "oracle": (0.6320, 0.9763, 0.9881),
}
TOLERANCE = 0.02


@pytest.fixture(scope="module")
def scores(default_run: ScenarioRun) -> dict[str, TrackScores]:
    stamps = [t.stamp_ns for t in default_run.truth]
    out = {}
    for name in TRACKER_NAMES:
        trajectories = run_tracker(make_tracker(name, truth=default_run.truth),
                                   default_run.frames)
        out[name] = score_tracks(default_run.truth, to_frames(trajectories, stamps),
                                 default_run.covered)   # the seed's protocol
    return out


def test_oracle_bounds_every_tracker(scores: dict[str, TrackScores]) -> None:
    for name, s in scores.items():
        assert scores["oracle"].hota >= s.hota, name
        assert scores["oracle"].idf1 >= s.idf1, name


def test_motion_models_beat_iou_alone(scores: dict[str, TrackScores]) -> None:
    for name in ("sort", "kiou", "bytetrack_l2", "bytetrack_iou"):
        assert scores[name].hota > scores["iout"].hota + 0.1, name


def test_bytetrack_l2_against_the_iou_trackers(scores: dict[str, TrackScores]) -> None:
    l2 = scores["bytetrack_l2"]
    assert l2.hota > scores["iout"].hota
    for name in ("sort", "kiou", "iout"):
        assert l2.mota >= scores[name].mota and l2.idf1 >= scores[name].idf1, name
        # HOTA: level (0.5183 vs 0.5187); fails if ByteTrack-L2 falls behind
        assert l2.hota >= scores[name].hota - 0.005, name


@pytest.mark.parametrize("name", TRACKER_NAMES)
def test_pinned_scores(scores: dict[str, TrackScores], name: str) -> None:
    hota, mota, idf1 = PINS[name]
    got = scores[name]
    assert got.hota == pytest.approx(hota, abs=TOLERANCE)
    assert got.mota == pytest.approx(mota, abs=TOLERANCE)
    assert got.idf1 == pytest.approx(idf1, abs=TOLERANCE)

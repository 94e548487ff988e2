"""``i24_track.why``: the run's ID switches and fragmentations, each with its cause."""

from __future__ import annotations

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import TracksArray
from i24_track.batch import run_tracker
from i24_track.evaluate import LAX_IOU, median_sizes, roadway_sequence
from i24_track.metrics import clear_mot
from i24_track.trackers import make_tracker
from i24_track.trajectories import to_frames
from i24_track.why import CAUSES, CameraEdges, SwitchEvents, WhyConfig, explain_switches

from .conftest import ScenarioRun

S = 100_000_000          # one 10 Hz step (ns)


def frame(k: int, ids: list[int], x: list[float], speed: float = 60.0,
          y: list[float] | None = None) -> TracksArray:
    n = len(ids)
    return TracksArray(stamp_ns=k * S, ids=ids, x=x, y=y or [20.0] * n, length=[15.0] * n,
                       width=[6.0] * n, height=[5.0] * n, speed=[speed] * n,
                       direction=[1] * n, classes=[0] * n, confidences=[1.0] * n,
                       status=[1] * n)


def explain(truth: list[TracksArray], tracks: list[TracksArray],
            edges: CameraEdges | None = None) -> SwitchEvents:
    return explain_switches(truth, tracks, (-1e6, 1e6), edges, WhyConfig(gap_steps=3))


def test_a_track_jumping_to_the_neighbour_is_a_merge() -> None:
    truth = [frame(k, [1, 2], [6.0 * k, 6.0 * k + 16.0]) for k in range(6)]
    # track 10 follows vehicle 1, then (k >= 3) sits on vehicle 2; track 11 picks up 1
    tracks = [frame(k, [10], [0.0]) if k == 0 else frame(
        k, [10, 12] if k < 3 else [11, 10], [6.0 * k, 6.0 * k + 16.0]) for k in range(6)]
    ev = explain(truth, tracks)
    assert ev.counts("switch")["merge"] == 2          # vehicle 1 (10 -> 11), 2 (12 -> 10)
    assert sorted(ev.truth_id.tolist()) == [1, 2]


def test_a_long_miss_is_a_gap_and_a_fragment() -> None:
    truth = [frame(k, [1], [6.0 * k]) for k in range(10)]
    tracks = [frame(k, [10] if k < 2 else [11], [6.0 * k]) if not 2 <= k < 7
              else frame(k, [99], [900.0]) for k in range(10)]      # elsewhere meanwhile
    ev = explain(truth, tracks)
    assert ev.counts("switch") == {"merge": 0, "gap": 1, "hand_off": 0, "stop_and_go": 0,
                                   "other": 0}
    assert ev.counts("fragment")["gap"] == 1 and len(ev.cause) == 1   # both at once
    assert ev.stamp_ns.tolist() == [7 * S]


def test_hand_off_and_stop_and_go_need_their_conditions() -> None:
    def run(speed: float, edge_x: float) -> dict[str, int]:
        truth = [frame(k, [1], [1.0 * k], speed) for k in range(6)]
        tracks = [frame(k, [10] if k < 3 else [11], [1.0 * k]) for k in range(6)]
        edges = CameraEdges(np.array([edge_x]), np.array([1], np.int8),
                            np.array(["P01C01_EB"], object))
        return explain(truth, tracks, edges).counts("switch")
    assert run(60.0, 10.0)["hand_off"] == 1             # 7 ft from the edge
    assert run(60.0, 500.0)["other"] == 1
    assert run(5.0, 500.0)["stop_and_go"] == 1


def test_switches_are_clears_own(default_run: ScenarioRun) -> None:
    """On the default scenario: as many switches as CLEAR's IDSW and fragments as its
    fragmentations, each with one cause; hand-offs named by camera-side."""
    stamps = [t.stamp_ns for t in default_run.truth]
    tracks = to_frames(run_tracker(make_tracker("sort"), default_run.frames), stamps)
    edges = CameraEdges.from_calibration(Calibration.load(default_run.bag / "calibration"))
    ev = explain_switches(default_run.truth, tracks, default_run.covered, edges)
    clear = clear_mot(roadway_sequence(default_run.truth, median_sizes(tracks),
                                       default_run.covered), LAX_IOU)
    assert sum(ev.counts("switch").values()) == clear.idsw > 0
    assert sum(ev.counts("fragment").values()) == clear.frag
    assert set(ev.cause) <= set(CAUSES) and len(edges.x) == 2 * 24
    assert all(name.endswith(("_EB", "_WB")) for name, _ in ev.by_side())

"""ByteTrack in roadway coordinates on tiny scenes with hand-computed outcomes."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_track.bytetrack import ByteTrack, ByteTrackConfig, nms

S = 100_000_000  # 0.1 s in ns


def boxes(stamp: int, x: list[float], y: list[float], conf: list[float],
          direction: list[int] | None = None) -> RoadwayBoxesArray:
    n = len(x)
    return RoadwayBoxesArray(
        stamp_ns=stamp, x=x, y=y, length=[15.0] * n, width=[6.0] * n, height=[5.0] * n,
        direction=direction or [1] * n, classes=[0] * n, confidences=conf,
        camera_ids=np.array(["C"] * n, dtype=object))


def test_birth_needs_a_confirming_match() -> None:
    trk = ByteTrack(ids=itertools.count(100))
    assert len(trk.update(boxes(0, [0.0], [20.0], [0.9]))) == 0       # tentative
    out = trk.update(boxes(S, [11.0], [20.0], [0.9]))                  # moved 11 ft (110 ft/s)
    assert out.ids.tolist() == [100]
    assert out.x[0] == pytest.approx(11.0, abs=0.5)


def test_low_score_boxes_only_continue_tracks() -> None:
    trk = ByteTrack()
    trk.update(boxes(0, [0.0], [20.0], [0.9]))
    trk.update(boxes(S, [11.0], [20.0], [0.9]))
    out = trk.update(boxes(2 * S, [22.0, 500.0], [20.0, 20.0], [0.2, 0.2]))
    assert out.ids.tolist() == [0] and out.status.tolist() == [1]     # matched in stage 2
    assert len(trk.trajectories) == 1                                  # no birth from low


def test_gate_and_direction() -> None:
    trk = ByteTrack(ByteTrackConfig(max_distance_ft=10.0))
    trk.update(boxes(0, [0.0], [20.0], [0.9]))
    trk.update(boxes(S, [11.0], [20.0], [0.9]))
    # 30 ft away from the prediction, and an opposite-direction box at the right place
    out = trk.update(boxes(2 * S, [52.0, 22.0], [20.0, 20.0], [0.9, 0.9], [1, -1]))
    assert out.status.tolist() == [2]                                  # coasting (LOST)


def test_track_ends_after_max_age() -> None:
    trk = ByteTrack(ByteTrackConfig(max_age_s=0.5))
    trk.update(boxes(0, [0.0], [20.0], [0.9]))
    trk.update(boxes(S, [11.0], [20.0], [0.9]))
    for k in range(2, 7):
        trk.update(boxes(k * S, [], [], []))
    assert len(trk.current(7 * S)) == 1                                # 0.5 s: still alive
    trk.update(boxes(7 * S, [], [], []))
    assert len(trk.current(7 * S)) == 0 and len(trk.finished) == 1


def test_fusion_nms_merges_overlapping_cameras() -> None:
    b = boxes(0, [0.0, 1.0, 40.0], [20.0, 20.3, 20.0], [0.8, 0.9, 0.7])
    assert nms(b, 0.1).tolist() == [1, 2]


def test_bad_boxes_are_dropped_and_counted() -> None:
    trk = ByteTrack()
    b = boxes(0, [0.0, np.nan, 5.0], [20.0, 20.0, 40.0], [0.9, 0.9, 0.005])
    trk.update(b)
    assert trk.dropped == 2


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="metric"):
        ByteTrackConfig(metric="mahalanobis")
    with pytest.raises(ValueError, match="high"):
        ByteTrackConfig(high=1.5)

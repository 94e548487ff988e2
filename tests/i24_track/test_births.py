"""Birth and de-duplication rules, the class size prior and the overlap stage, on tiny
scenes with hand-computed answers."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.arrays import RoadwayBoxesArray, TrackStatus
from i24_msgs_py.classes import MEAN_SIZE_FT, VehicleClass
from i24_track.kalman import KalmanBank, KalmanParams
from i24_track.trackers import make_tracker
from i24_track.trackers.births import duplicates, explained, speed_prior

S = 100_000_000


def fp(x: list[float], y: list[float], length: float = 15.0, direction: int = 1
       ) -> tuple[np.ndarray, ...]:
    n = len(x)
    return (np.array(x, float), np.array(y, float), np.full(n, length), np.full(n, 6.0),
            np.full(n, direction))


def test_speed_prior_takes_the_lane_then_the_direction_then_the_fitted_mean() -> None:
    tracks = fp([100.0, 150.0, 120.0], [18.0, 18.0, 30.0])
    speed = np.array([10.0, 20.0, 60.0])
    boxes = fp([130.0, 130.0, 900.0], [18.0, 42.0, 18.0])
    got = speed_prior(boxes, tracks, speed, 300.0, 109.0)
    # same lane: (10 + 20) / 2; no track in lane 42: the direction's mean (10+20+60)/3;
    # nothing within 300 ft: the fitted mean
    assert got.tolist() == pytest.approx([15.0, 30.0, 109.0])
    wb = fp([130.0], [-18.0], direction=-1)
    assert speed_prior(wb, tracks, speed, 300.0, 109.0).tolist() == [-109.0]
    assert speed_prior(boxes, tracks, speed, 0.0, 109.0).tolist() == [109.0] * 3


def test_explained_boxes_overlap_a_track_like_nms_would_merge() -> None:
    tracks = fp([0.0], [18.0])
    # 11 ft behind: overlap 4 of 26 ft -> IoU 0.154 > 0.1; 14 ft: 1/29 = 0.034; other lane
    boxes = fp([11.0, 14.0, 0.0], [18.0, 18.0, 30.0])
    assert explained(boxes, tracks, 0.1).tolist() == [True, False, False]
    assert explained(boxes, tracks, 1.0).tolist() == [False] * 3


def test_duplicates_drop_the_younger_track() -> None:
    tracks = fp([0.0, 5.0, 100.0], [18.0, 18.0, 18.0])        # IoU(0, 1) = 10/20 = 0.5
    born = np.array([5 * S, 2 * S, 0])
    assert duplicates(tracks, born, 0.1).tolist() == [True, False, False]
    assert duplicates(tracks, born, 0.6).tolist() == [False, False, False]
    other_way = fp([0.0, 5.0], [18.0, 18.0])
    other_way[4][1] = -1                                      # opposite direction: never
    assert duplicates(other_way, born[:2], 0.1).tolist() == [False, False]


def test_class_size_prior_at_birth() -> None:
    params = KalmanParams()
    bank = KalmanBank(params)
    meas = np.array([[0.0, 18.0, 20.0, 7.0, 5.0]])
    bank.spawn(meas, np.array([50.0]), np.array([VehicleClass.SEDAN]))
    prior = np.array(MEAN_SIZE_FT[VehicleClass.SEDAN])
    p0, r = np.array(params.p0[2:5]), np.array(params.r[2:5])
    assert bank.x[0, 2:5] == pytest.approx((p0 * meas[0, 2:5] + r * prior) / (p0 + r))
    assert bank.x[0, 2] == pytest.approx(0.8337 * 20.0 + 0.1663 * 14.988, abs=1e-3)
    assert np.diag(bank.p[0])[2:5] == pytest.approx(p0 * r / (p0 + r))
    assert bank.x[0, :2].tolist() == [0.0, 18.0] and bank.x[0, 5] == 50.0
    plain = KalmanBank(KalmanParams(class_sizes=()))
    plain.spawn(meas, np.array([50.0]), np.array([0]))
    assert plain.x[0, 2:5].tolist() == [20.0, 7.0, 5.0]
    with pytest.raises(ValueError, match="class_sizes"):
        KalmanParams(class_sizes=((15.0, 6.0, 5.0),))


def box(stamp: int, x: list[float], y: list[float], conf: list[float]) -> RoadwayBoxesArray:
    n = len(x)
    return RoadwayBoxesArray(stamp_ns=stamp, x=x, y=y, length=[15.0] * n, width=[6.0] * n,
                             height=[5.0] * n, direction=[1] * n, classes=[0] * n,
                             confidences=conf, camera_ids=np.array(["C"] * n, dtype=object))


def test_overlap_stage_keeps_a_track_across_a_hand_off() -> None:
    # A car at 100 ft/s; at step 3 the next pole's camera sees it 11 ft further on (a
    # drifted homography): beyond the 10-ft gate, but its footprint overlaps the track's
    # by IoU 4/26 > 0.1, the state-space NMS rule for one vehicle.
    def run(overlap: bool) -> tuple[list[str], int]:
        trk = make_tracker("bytetrack_l2", min_length=1, overlap_match=overlap)
        for k in range(3):
            trk.update(box(k * S, [10.0 * k], [18.0], [0.9]))
        out = trk.update(box(3 * S, [30.0 + 11.0], [18.0], [0.9]))
        return [TrackStatus(int(v)).name for v in out.status], len(trk.track_ids)
    assert run(True) == (["CONFIRMED"], 1)   # matched, no new track
    status, n = run(False)
    assert status == ["LOST"] and n == 1     # coasting; the box is explained: no birth

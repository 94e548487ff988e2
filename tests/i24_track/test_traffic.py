"""The lane speed around a track (:func:`i24_track.trackers.traffic.lane_speed`)."""

from __future__ import annotations

import numpy as np

from i24_track.trackers.traffic import lane_speed


def _fp(x: list[float], y: list[float], d: list[int]) -> tuple[np.ndarray, ...]:
    n = len(x)
    return (np.array(x, float), np.array(y, float), np.full(n, 15.0), np.full(n, 6.0),
            np.array(d, np.int8))


def test_lane_then_direction_then_nan() -> None:
    tracks = _fp([1000, 1100, 1050, 1000, 5000], [6, 6, 18, 6, 6], [1, 1, 1, -1, 1])
    speed = np.array([20.0, 30.0, 90.0, -100.0, 60.0])
    query = _fp([1020, 1040, 1020, 3000], [6, 30, 6, 6], [1, 1, -1, 1])
    got = lane_speed(query, tracks, speed, 150.0)
    # its lane (y 0-12): 20 and 30; no track in its lane (y 24-36): the direction's three;
    # WB: the WB one; nothing within the neighbouring bins: NaN
    np.testing.assert_allclose(got[:3], [25.0, (20 + 30 + 90) / 3, -100.0])
    assert np.isnan(got[3])


def test_only_the_neighbouring_bins_count() -> None:
    tracks = _fp([0, 140, 160, 460], [6, 6, 6, 6], [1, 1, 1, 1])   # bins 0, 0, 1, 3
    speed = np.array([10.0, 20.0, 30.0, 40.0])
    got = lane_speed(_fp([10, 470], [6, 6], [1, 1]), tracks, speed, 150.0)
    np.testing.assert_allclose(got, [20.0, 40.0])   # bins -1..1: 10, 20, 30; bins 2..4: 40

"""Streaming background averages: windows, overlap, skipped frames."""

from __future__ import annotations

from collections import Counter

import cv2
import numpy as np
import pytest

from i24_calib.reestimate.background import (
    BackgroundAccumulator,
    BackgroundConfig,
    decode_jpeg,
)
from i24_msgs_py.errors import I24Error

_NS = 1_000_000_000


def _frame(value: float) -> np.ndarray:
    return np.full((4, 6, 3), value, np.uint8)


def test_windows_with_half_overlap_average_their_frames() -> None:
    acc = BackgroundAccumulator("P01C01", BackgroundConfig(window_s=4.0, overlap=0.5,
                                                           min_frames=1))
    out = []
    for k in range(10):  # 1 fps, frame value = its second
        out += acc.add(k * _NS, _frame(10.0 * k))
    out += acc.flush()
    starts = [b.start_ns // _NS for b in out]
    assert starts[:4] == [0, 2, 4, 6]  # every 2 s, each 4 s long
    full = [b for b in out if b.n_frames == 4]
    assert [float(b.image.mean()) for b in full] == [15.0, 35.0, 55.0, 75.0]  # 4-frame means
    assert all(b.end_ns - b.start_ns == 4 * _NS for b in full[:3])  # the flushed one: cut
    assert out[0].center_ns == 2 * _NS


def test_bad_frames_are_skipped_and_counted() -> None:
    counts: Counter = Counter()
    acc = BackgroundAccumulator("P01C01", BackgroundConfig(window_s=2.0, min_frames=2), counts)
    acc.add(2 * _NS, _frame(1))
    acc.add(1 * _NS, _frame(1))                      # out of order
    acc.add(3 * _NS, np.zeros((5, 5, 3), np.uint8))  # wrong size
    assert counts == Counter(out_of_order=1, wrong_size=1)
    acc.flush()
    assert counts["short_window"] >= 1  # a window of one frame is not a background


def test_decode_jpeg_round_trip_and_corrupt() -> None:
    img = np.random.default_rng(0).integers(0, 255, (20, 30, 3), dtype=np.uint8)
    ok, jpg = cv2.imencode(".png", img)
    assert ok
    np.testing.assert_array_equal(decode_jpeg(jpg.tobytes()), img)
    assert decode_jpeg(b"\xff\xd8 not a jpeg") is None
    assert decode_jpeg(b"") is None


@pytest.mark.parametrize(("kwargs", "field"), [({"window_s": 0}, "window_s"),
                                               ({"overlap": 1.0}, "overlap"),
                                               ({"min_frames": 0}, "min_frames")])
def test_config_errors_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(I24Error, match=field):
        BackgroundConfig(**kwargs)

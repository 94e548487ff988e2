"""Projection of a camera's image boxes: the right side wins, others are counted; frames
projected together give what each gives alone."""

from __future__ import annotations

import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.errors import I24Error
from i24_track.projection import ProjectionStats, project_image_boxes, project_image_frames


def _corners(cal: Calibration, x: np.ndarray, y: np.ndarray, d: np.ndarray) -> list:
    out = []
    for xi, yi, di in zip(x, y, d, strict=True):
        c, _ = cal.roadway_to_image("P01C01", int(di), np.array([xi]), np.array([yi]),
                                    np.array([15.0]), np.array([6.0]), np.array([5.0]),
                                    np.array([di]))
        out.append(c[0])
    return out


def test_boxes_go_to_their_side(circle_calibration: Calibration) -> None:
    x = np.array([2250.0, 2260.0, 2240.0])
    y = np.array([30.0, 42.0, -30.0])
    d = np.array([1, 1, -1])
    corners = _corners(circle_calibration, x, y, d)
    corners.append(np.full((8, 2), np.nan))
    boxes = ImageBoxesArray(stamp_ns=5, camera_id="P01C01", corners=np.array(corners),
                            classes=[0, 1, 2, 3], confidences=[0.9, 0.8, 0.7, 0.6])
    stats = ProjectionStats()
    road = project_image_boxes(boxes, circle_calibration, stats)
    np.testing.assert_allclose(road.x, x, atol=0.01)
    np.testing.assert_allclose(road.y, y, atol=0.01)
    assert road.direction.tolist() == [1, 1, -1]
    assert road.classes.tolist() == [0, 1, 2] and road.stamp_ns == 5
    assert stats.boxes_in == 4 and stats.boxes_out == 3 and stats.dropped == {"nonfinite": 1}


def test_frames_projected_together_equal_each_alone(circle_calibration: Calibration) -> None:
    rng = np.random.default_rng(3)
    frames = []
    for k, n in enumerate([3, 0, 1, 4]):   # an empty frame among them
        d = rng.choice([1, -1], n)
        corners = _corners(circle_calibration, rng.uniform(2150, 2350, n),
                           d * rng.uniform(15, 55, n), d)
        if n == 4:
            corners[1] = np.full((8, 2), np.nan)   # dropped, counted
        frames.append(ImageBoxesArray(
            stamp_ns=k * 100, camera_id="P01C01", corners=np.array(corners).reshape(n, 8, 2),
            classes=np.arange(n), confidences=np.full(n, 0.9)))
    together, alone = ProjectionStats(), ProjectionStats()
    batch = project_image_frames(frames, circle_calibration, together)
    single = [project_image_boxes(f, circle_calibration, alone) for f in frames]
    assert [len(b) for b in batch] == [len(s) for s in single] == [3, 0, 1, 3]
    for b, s in zip(batch, single, strict=True):
        assert b.stamp_ns == s.stamp_ns
        for name in ("x", "y", "length", "width", "height", "direction", "classes"):
            np.testing.assert_array_equal(getattr(b, name), getattr(s, name))
    assert together == alone and together.dropped == {"nonfinite": 1}
    assert project_image_frames([], circle_calibration) == []
    other = ImageBoxesArray(stamp_ns=0, camera_id="P01C02")
    with pytest.raises(I24Error, match="several cameras"):
        project_image_frames([frames[0], other], circle_calibration)


def test_a_negative_fitted_height_takes_the_class_height(circle_calibration: Calibration
                                                         ) -> None:
    c, _ = circle_calibration.roadway_to_image(
        "P01C01", 1, np.array([2250.0, 2270.0]), np.array([30.0, 30.0]), np.array([15.0, 15.0]),
        np.array([6.0, 6.0]), np.array([-3.0, 5.0]), np.array([1, 1]))   # tops below bottoms
    stats = ProjectionStats()
    out = project_image_boxes(ImageBoxesArray(stamp_ns=1, camera_id="P01C01", corners=c,
                                              classes=[4, 0], confidences=[0.9, 0.9]),
                              circle_calibration, stats)
    assert len(out) == 2 and stats.height_from_class == 1
    semi = circle_calibration.class_heights(np.array([4]))[0]
    assert out.height[0] == pytest.approx(semi) and out.height[1] == pytest.approx(5.0, abs=0.1)

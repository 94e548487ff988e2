"""Projection of one camera frame's image boxes: the right side wins, others are counted."""

from __future__ import annotations

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import ImageBoxesArray
from i24_track.projection import ProjectionStats, project_image_boxes


def test_boxes_go_to_their_side(circle_calibration: Calibration) -> None:
    x = np.array([2250.0, 2260.0, 2240.0])
    y = np.array([30.0, 42.0, -30.0])
    d = np.array([1, 1, -1])
    corners = []
    for xi, yi, di in zip(x, y, d, strict=True):
        c, _ = circle_calibration.roadway_to_image(
            "P01C01", int(di), np.array([xi]), np.array([yi]), np.array([15.0]),
            np.array([6.0]), np.array([5.0]), np.array([di]))
        corners.append(c[0])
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

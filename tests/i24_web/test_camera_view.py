"""View (c): boxes of the frame's stamp, tracks projected through the homography in force."""

from __future__ import annotations

import base64

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import (
    Direction,
    HomographyRecord,
    HomographySource,
    ImageBoxesArray,
    TracksArray,
)
from i24_web.camera_view import CameraView


def _tracks(stamp: int, x: list[float], direction: list[int]) -> TracksArray:
    n = len(x)
    return TracksArray(stamp_ns=stamp, ids=np.arange(1, n + 1), x=x,
                       y=[18.0 * d for d in direction], length=[16.0] * n, width=[6.0] * n,
                       height=[5.0] * n, speed=[80.0] * n,
                       direction=direction, classes=[0] * n, confidences=[1.0] * n,
                       status=[1] * n)


def test_tracks_are_projected_as_the_calibration_projects_them(
        circle_calibration: Calibration) -> None:
    view = CameraView("P01C01", circle_calibration)
    tracks = _tracks(20, [2250.0, 2300.0], [1, -1])
    view.add_tracks(_tracks(10, [0.0], [1]))
    view.add_tracks(tracks)
    view.add_image(25, b"\xff\xd8jpeg")
    view.add_boxes(ImageBoxesArray(stamp_ns=25, camera_id="P01C01", corners=np.zeros((3, 8, 2)),
                                   classes=[0, 0, 0], confidences=[1, 1, 1]))
    frame = view.frame()
    assert frame is not None and view.frame() is None              # once per frame
    assert base64.b64decode(frame["jpeg"]) == b"\xff\xd8jpeg" and len(frame["boxes"]) == 3
    assert frame["tracks_stamp"] == 20e-9                          # the newest before 25
    assert sorted(frame["tracks"]["d"]) == [-1, 1]
    for k, d in enumerate(frame["tracks"]["d"]):
        i = frame["tracks"]["id"][k] - 1
        corners, _ = circle_calibration.roadway_to_image(
            "P01C01", d, tracks.x[[i]], tracks.y[[i]], tracks.length[[i]], tracks.width[[i]],
            tracks.height[[i]], tracks.direction[[i]])
        assert np.allclose(frame["tracks"]["corners"][k], corners[0], atol=0.06)


def test_a_homography_record_replaces_the_sides_p(circle_calibration: Calibration) -> None:
    view = CameraView("P01C01", circle_calibration)
    side = circle_calibration.side("P01C01", 1)
    shifted = side.p.copy()
    shifted[0] += 50.0 * shifted[2]                                 # 50 px to the right
    view.set_homography(HomographyRecord("P01C01", Direction.EB, side.h, shifted,
                                         source=HomographySource.DYNAMIC))
    view.add_tracks(_tracks(5, [2250.0], [1]))
    view.add_image(5, b"x")
    after = view.frame()
    assert after is not None and after["sources"] == {"EB": "dynamic"}
    before, _ = circle_calibration.roadway_to_image("P01C01", 1, np.array([2250.0]),
                                                    np.array([18.0]), np.array([16.0]),
                                                    np.array([6.0]), np.array([5.0]),
                                                    np.array([1]))
    moved = np.asarray(after["tracks"]["corners"][0]) - before[0]
    assert np.allclose(moved[:, 0], 50.0, atol=0.06) and np.allclose(moved[:, 1], 0, atol=0.06)

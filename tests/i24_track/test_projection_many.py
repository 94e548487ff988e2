"""Frames of many cameras projected in one pass (one H / P per box) equal each frame
projected alone (one H / P per call), bit for bit, drops and counts included."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.errors import I24Error
from i24_sim.camera_load import camera_load
from i24_track.projection import ProjectionStats, project_corners, project_frames_corners

_COLUMNS = ("x", "y", "length", "width", "height")


@pytest.fixture(scope="module")
def frames() -> tuple:
    load = camera_load(9, boxes=12, seed=4, undefined_sides=("P02C02_EB", "P03C01_WB"))
    rng = np.random.default_rng(1)
    cams, corners, classes = [], [], []
    for k in range(24):   # cameras repeat, some frames empty or malformed
        cam = load.camera_ids[k % len(load.camera_ids)]
        n = int(rng.integers(0, 13)) if k not in (5, 7, 9) else 6
        c = load.corners[cam][rng.permutation(12)[:n]] + rng.normal(0, 0.5, (n, 8, 2))
        cls = load.classes[:n].copy()
        if k == 5:
            c[0] = np.nan                  # NONFINITE
        if k == 7:
            cls[0] = 200                   # unknown class: no height fallback in that frame
        if k == 9:
            c[:, 4:] = c[:, :4] + (0.0, 4.0)   # tops below the footprint: fallback
        cams.append(cam)
        corners.append(c)
        classes.append(cls)
    return load, cams, corners, classes


def test_many_cameras_in_one_pass_equal_each_frame_alone(frames: tuple) -> None:
    load, cams, corners, classes = frames
    counts = np.array([len(c) for c in corners])
    together, alone = ProjectionStats(), ProjectionStats()
    cols, direction, keep = project_frames_corners(
        cams, [load.calibration] * len(cams), counts, np.concatenate(corners),
        np.concatenate(classes), together)
    parts = [project_corners(cam, c, cls, load.calibration, alone)
             for cam, c, cls in zip(cams, corners, classes, strict=True)]
    np.testing.assert_array_equal(keep, np.concatenate([p[2] for p in parts]))
    np.testing.assert_array_equal(direction, np.concatenate([p[1] for p in parts]))
    for name in _COLUMNS:
        np.testing.assert_array_equal(cols[name], np.concatenate([p[0][name] for p in parts]))
    assert together == alone
    assert together.dropped["nonfinite"] == 1
    assert together.height_from_class > 0 and 0 < keep.sum() < len(keep)


def test_a_camera_side_without_a_homography_drops_only_its_boxes(frames: tuple) -> None:
    load = frames[0]
    cam = "P02C02"
    corners = load.corners[cam]
    cols, direction, keep = project_frames_corners(
        [cam], [load.calibration], np.array([len(corners)]), corners, load.classes)
    assert set(direction[keep].tolist()) == {-1}   # the EB side is undefined
    assert keep.sum() > 0


def test_frames_and_boxes_must_agree(frames: tuple) -> None:
    load = frames[0]
    with pytest.raises(I24Error, match="2 frames with 12 boxes"):
        project_frames_corners(["P01C01", "P01C02"], [load.calibration] * 2,
                               np.array([6, 6]), load.corners["P01C01"][:5], load.classes[:5])

"""Samples (mirror, I24-3D CSV) and the AP computation."""

from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from i24_detect.box_coder import corners_from_params
from i24_detect.dataset import CORNER_COLUMNS, Sample, flip, load_i24_3d
from i24_detect.evaluate import average_precision
from i24_detect.inference import Detections
from i24_msgs_py.errors import I24Error


def _box(cx: float, cy: float) -> np.ndarray:
    p = torch.tensor([[cx, cy, 20.0, 4, 3, -8, 0, -10]])
    return corners_from_params(p).numpy()[0]


def test_flip_twice_is_the_identity_and_swaps_sides() -> None:
    img = np.random.default_rng(0).integers(0, 255, (20, 30, 6), dtype=np.uint8)
    s = Sample("C", 0, img, _box(10, 10)[None].astype(np.float32), np.array([1]),
               np.array([[1.0, 0.5, 0.0], [0.2, 1.0, 0.0], [3.0, -5.0, 1.0]]))
    f = flip(s)
    np.testing.assert_array_equal(f.image[:, 0], img[:, -1])
    # fbr (right) of the mirror is the mirrored fbl (left) of the original
    assert f.corners[0, 0, 0] == pytest.approx(29 - s.corners[0, 1, 0])
    back = flip(f)
    np.testing.assert_allclose(back.corners, s.corners, atol=1e-5)
    np.testing.assert_allclose(back.vps, s.vps, atol=1e-9)
    np.testing.assert_array_equal(back.image, img)


def test_average_precision_known_answers() -> None:
    gt = [np.stack([_box(50, 50), _box(150, 80)])]
    perfect = [Detections(gt[0], np.zeros(2, np.uint8), np.array([0.9, 0.8], np.float32))]
    ap, err = average_precision(perfect, gt)
    assert ap == pytest.approx(1.0) and err == pytest.approx(0.0)
    half = [Detections(np.stack([_box(50, 50), _box(400, 400)]), np.zeros(2, np.uint8),
                       np.array([0.9, 0.8], np.float32))]
    assert average_precision(half, gt)[0] == pytest.approx(0.5)
    fp_first = [Detections(np.stack([_box(400, 400), _box(50, 50)]), np.zeros(2, np.uint8),
                           np.array([0.9, 0.8], np.float32))]
    assert average_precision(fp_first, gt)[0] == pytest.approx(0.25)  # P = 1/2 at R = 1/2
    assert average_precision([Detections(np.zeros((0, 8, 2)), np.zeros(0, np.uint8),
                                         np.zeros(0, np.float32))], gt)[0] == 0.0


def test_i24_3d_csv_loader(tmp_path: Path) -> None:
    img = np.full((270, 480, 3), 100, np.uint8)
    cv2.imwrite(str(tmp_path / "f0.png"), img)
    corners = _box(100, 100)
    with (tmp_path / "labels.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["image", "camera", "class", *CORNER_COLUMNS])
        w.writerow(["f0.png", "P01C01", 3, *corners.ravel()])
    (s,) = load_i24_3d(tmp_path / "labels.csv", size=(240, 135))
    assert s.image.shape == (135, 240, 6) and s.classes.tolist() == [3]
    np.testing.assert_allclose(s.corners[0], corners * 0.5, rtol=1e-6)
    (tmp_path / "bad.csv").write_text("image,camera\nf0.png,P01C01\n")
    with pytest.raises(I24Error, match="missing columns"):
        load_i24_3d(tmp_path / "bad.csv")

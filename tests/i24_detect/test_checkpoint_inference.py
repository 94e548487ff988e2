"""Checkpoints (safe format, clear errors), NMS, the model runner's bad-input handling."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from i24_detect.checkpoint import load_checkpoint, save_checkpoint
from i24_detect.inference import Detector, nms
from i24_detect.model import DetectorConfig, RetinaNet3D
from i24_detect.model_runner import ModelRunner
from i24_msgs_py.errors import I24Error

CFG = DetectorConfig(width=0.25, fpn_channels=16, head_convs=1,
                     anchor_sizes=(12.0, 24.0, 48.0, 96.0, 192.0))


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("ckpt") / "m.pt"
    save_checkpoint(path, RetinaNet3D(CFG).eval(), (160, 90), {"steps": 0})
    return path


def test_round_trip_gives_the_same_outputs(checkpoint: Path) -> None:
    model, size, extra = load_checkpoint(checkpoint)
    assert size == (160, 90) and extra == {"steps": 0} and model.config == CFG
    again, _, _ = load_checkpoint(checkpoint)
    x = torch.rand(1, 6, 90, 160)
    with torch.no_grad():
        torch.testing.assert_close(model(x), again(x))


def test_checkpoint_errors(tmp_path: Path, checkpoint: Path) -> None:
    with pytest.raises(I24Error, match="no such checkpoint"):
        load_checkpoint(tmp_path / "none.pt")
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(I24Error, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "bad.pt")
    doc = torch.load(checkpoint, weights_only=True)
    doc["config"]["fpn_channels"] = 32  # weights of another architecture
    torch.save(doc, tmp_path / "mismatch.pt")
    with pytest.raises(I24Error, match="does not match"):
        load_checkpoint(tmp_path / "mismatch.pt")


def test_nms_keeps_the_best_of_each_cluster() -> None:
    boxes = torch.tensor([[0.0, 0, 10, 10], [1, 1, 11, 11], [50, 50, 60, 60], [0, 0, 9, 10]])
    scores = torch.tensor([0.6, 0.9, 0.5, 0.3])
    assert nms(boxes, scores, 0.5).tolist() == [1, 2]


def test_runner_counts_bad_frames_and_applies_the_mask(checkpoint: Path, tmp_path: Path
                                                       ) -> None:
    frame = np.full((180, 320, 3), 90, np.uint8)
    ok, jpg = cv2.imencode(".jpg", frame)
    runner = ModelRunner(checkpoint, score=0.0, batch=2)
    assert runner.add(1, b"\x00garbage") == [] and runner.counts["frames_corrupt"] == 1
    assert runner.add(2, jpg.tobytes()) == []              # waiting for a batch of 2
    small = cv2.imencode(".jpg", frame[:100])[1].tobytes()
    assert runner.add(3, small) == [] and runner.counts["frames_wrong_size"] == 1
    out = runner.add(4, jpg.tobytes())
    assert [f.stamp_ns for f in out] == [2, 4] and len(out[0].corners) > 0
    mask = np.zeros((180, 320), np.uint8)  # keep nothing
    cv2.imwrite(str(tmp_path / "mask.png"), mask)
    masked = ModelRunner(checkpoint, score=0.0, mask=tmp_path / "mask.png")
    assert len(masked.add(5, jpg.tobytes())[0].corners) == 0
    assert masked.counts["boxes_masked"] > 0
    with pytest.raises(I24Error, match="not a readable image"):
        ModelRunner(checkpoint, mask=tmp_path / "none.png")


def test_detector_scales_back_to_original_pixels(checkpoint: Path) -> None:
    det = Detector(checkpoint, score=0.0, max_boxes=5)
    x = np.random.default_rng(0).integers(0, 255, (1, 90, 160, 6), dtype=np.uint8)
    half = det.detect(x, scale=0.5)[0]
    full = det.detect(x, scale=1.0)[0]
    np.testing.assert_allclose(half.corners, 2 * full.corners, rtol=1e-5)

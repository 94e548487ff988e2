"""The model shipped with the project: small, safe to load, and it finds the vehicles of
held-out frames."""

from __future__ import annotations

from pathlib import Path

from i24_detect.evaluate import evaluate_bag
from i24_detect.inference import Detector
from i24_detect.model_runner import DEFAULT_CHECKPOINT


def test_shipped_model_is_small_and_loads() -> None:
    assert DEFAULT_CHECKPOINT.is_file(), "the shipped model is missing"
    assert DEFAULT_CHECKPOINT.stat().st_size <= 50e6
    det = Detector(DEFAULT_CHECKPOINT)
    assert det.model.config.depth == 18 and det.input_size == (480, 270)
    assert det.extra["steps"] > 100


def test_shipped_model_on_held_out_frames(frames_bag: Path) -> None:
    scores, frames = evaluate_bag(Detector(DEFAULT_CHECKPOINT), frames_bag, every=5,
                                  progress=False)
    assert scores.frames == 48  # 12 cameras x frames 0, 5, 10, 15
    # regression floor for the shipped model (the 0.8 / 0.8 is measured on the full
    # 60 s in the closing note; this is 4 frames per camera)
    assert scores.road_recall >= 0.6 and scores.road_precision >= 0.6
    assert scores.ap50 >= 0.5
    assert all(f.corners.shape[1:] == (8, 2) for f in frames)

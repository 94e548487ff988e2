"""The simulated detector of :mod:`~i24_sim.detector_model` over a block of frames at once.

Same error model (misses rising with occlusion and range, corner jitter, class confusion,
duplicates, false positives shaped like the frame's real boxes), drawn from one generator
per (seed, camera, block) instead of one per frame, so a camera's block costs a handful of
numpy calls whatever its number of frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i24_msgs_py.classes import NUM_CLASSES
from i24_sim.block_views import BlockView
from i24_sim.detector_model import detect_and_jitter
from i24_sim.scenario import DetectionConfig

__all__ = ["BlockDetections", "simulate_block_detections"]

#: The false positives' vertical placement: from this share of the image height down.
_FP_TOP = 0.4


@dataclass(frozen=True)
class BlockDetections:
    """One camera's detections over a block, sorted by frame.

    Attributes:
        frame: (K,) frame within the block.  corners: (K, 8, 2) float32 px.
        classes: (K,) uint8.  confidences: (K,) float32.  n_frames: frames in the block.
    """

    frame: np.ndarray
    corners: np.ndarray
    classes: np.ndarray
    confidences: np.ndarray
    n_frames: int

    def __len__(self) -> int:
        return len(self.frame)

    def frame_bounds(self) -> np.ndarray:
        """(F + 1,) offsets: frame ``f``'s detections are ``[bounds[f], bounds[f + 1])``."""
        return np.searchsorted(self.frame, np.arange(self.n_frames + 1))


def simulate_block_detections(view: BlockView, classes: np.ndarray, cfg: DetectionConfig,
                              rng: np.random.Generator, image_size: tuple[int, int]
                              ) -> BlockDetections:
    """Detections of one camera over a block from its truth boxes (``classes``: (M,) their
    true class ids)."""
    far, hidden, keep, corners = detect_and_jitter(view.range_ft, view.visible, view.corners,
                                                   cfg, rng)
    cls = classes[keep].astype(np.uint8)
    confuse = rng.random(len(cls)) < cfg.class_confusion
    cls = np.where(confuse, rng.integers(0, NUM_CLASSES, len(cls)), cls).astype(np.uint8)
    conf = np.clip(0.95 - 0.5 * hidden[keep] - 0.3 * far[keep]
                   + 0.05 * rng.standard_normal(len(cls)), 0.05, 1.0)
    frame = view.frame[keep]
    dup = rng.random(len(cls)) < cfg.duplicate_rate
    dup_corners = corners[dup] + rng.standard_normal((int(dup.sum()), 8, 2)) \
        * 3 * cfg.corner_noise_px
    fp_frame, fp_corners = _false_positives(view, cfg.false_positives_per_frame, rng,
                                            image_size)
    n_fp = len(fp_frame)
    all_frame = np.concatenate([frame, frame[dup], fp_frame])
    order = np.argsort(all_frame, kind="stable")
    return BlockDetections(
        all_frame[order],
        np.concatenate([corners, dup_corners, fp_corners])[order].astype(np.float32),
        np.concatenate([cls, cls[dup], rng.integers(0, NUM_CLASSES, n_fp)])[order]
        .astype(np.uint8),
        np.concatenate([conf, conf[dup] * 0.6, rng.uniform(0.05, 0.4, n_fp)])[order]
        .astype(np.float32),
        view.n_frames)


def _false_positives(view: BlockView, rate: float, rng: np.random.Generator,
                     image_size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Poisson(``rate``) boxes per frame shaped like a random real box of the same frame,
    moved to random image positions (none in a frame without real boxes)."""
    bounds = np.searchsorted(view.frame, np.arange(view.n_frames + 1))
    counts = np.diff(bounds)
    n = rng.poisson(rate, view.n_frames) * (counts > 0)
    frame = np.repeat(np.arange(view.n_frames), n)
    if not len(frame):
        return frame, np.zeros((0, 8, 2))
    pick = bounds[frame] + (rng.random(len(frame)) * counts[frame]).astype(np.int64)
    src = view.corners[pick]
    target = rng.uniform([0, image_size[1] * _FP_TOP], image_size, (len(frame), 1, 2))
    return frame, src - src.mean(axis=1, keepdims=True) + target

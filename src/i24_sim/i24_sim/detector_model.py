"""A simulated detector that errs like a real one (parameters: ``detections`` section).

From a camera view's truth boxes it drops boxes (more when occluded or far), jitters the
corners (more when occluded), confuses classes, duplicates some boxes, adds false positives,
and reports confidences that fall with occlusion and range.  Deterministic per
(seed, camera, frame).
"""

from __future__ import annotations

import numpy as np

from i24_msgs_py.classes import NUM_CLASSES
from i24_sim.scenario import DetectionConfig
from i24_sim.views import CameraView

__all__ = ["detect_and_jitter", "simulate_detections"]


def simulate_detections(view: CameraView, classes: np.ndarray, cfg: DetectionConfig,
                        rng: np.random.Generator, image_size: tuple[int, int]
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Detections of one camera frame.

    Args:
        view: the frame's truth boxes.  classes: (M,) their true class ids.
        rng: this (camera, frame)'s generator.  image_size: (width, height) px.
    Returns:
        corners (K, 8, 2) px, classes (K,) uint8, confidences (K,) float32.
    """
    far, hidden, keep, corners = detect_and_jitter(view.range_ft, view.visible, view.corners,
                                                   cfg, rng)
    cls = classes[keep].astype(np.uint8).copy()
    confuse = rng.random(len(cls)) < cfg.class_confusion
    cls[confuse] = rng.integers(0, NUM_CLASSES, confuse.sum())
    conf = np.clip(0.95 - 0.5 * hidden[keep] - 0.3 * far[keep]
                   + 0.05 * rng.standard_normal(len(cls)), 0.05, 1.0)
    dup = rng.random(len(cls)) < cfg.duplicate_rate
    dup_corners = corners[dup] + rng.standard_normal((dup.sum(), 8, 2)) * 3 * cfg.corner_noise_px
    fp_corners = _false_positives(view, rng.poisson(cfg.false_positives_per_frame), rng,
                                  image_size)
    n_fp = len(fp_corners)  # none where the view is empty: nothing to shape them on
    out_corners = np.concatenate([corners, dup_corners, fp_corners])
    out_cls = np.concatenate([cls, cls[dup], rng.integers(0, NUM_CLASSES, n_fp)])
    out_conf = np.concatenate([conf, conf[dup] * 0.6, rng.uniform(0.05, 0.4, n_fp)])
    return out_corners, out_cls.astype(np.uint8), out_conf.astype(np.float32)


def detect_and_jitter(range_ft: np.ndarray, visible: np.ndarray, truth_corners: np.ndarray,
                      cfg: DetectionConfig, rng: np.random.Generator
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Which of M truth boxes are detected (misses rise with range and occlusion) and their
    jittered corners: ``(far (M,), hidden (M,), kept (M,) bool, corners (K, 8, 2))``."""
    far = np.clip(range_ft / cfg.far_range_ft, 0.0, 1.0)
    hidden = 1.0 - visible
    p_miss = np.clip(cfg.miss_rate + cfg.far_miss_rate * far**2
                     + cfg.occluded_miss_rate * hidden**2, 0.0, 1.0)
    keep = (rng.random(len(visible)) >= p_miss) & (visible >= cfg.min_visible_fraction)
    sigma = cfg.corner_noise_px * (1.0 + 2.0 * hidden[keep])
    base = truth_corners[keep]
    shift = rng.standard_normal((len(base), 1, 2)) * sigma[:, None, None]
    corners = base + shift + rng.standard_normal(base.shape) * sigma[:, None, None] * 0.5
    return far, hidden, keep, corners


def _false_positives(view: CameraView, n: int, rng: np.random.Generator,
                     image_size: tuple[int, int]) -> np.ndarray:
    """Boxes shaped like real ones of this view, moved to random image positions."""
    if n == 0 or len(view.corners) == 0:
        return np.zeros((0, 8, 2))
    src = view.corners[rng.integers(0, len(view.corners), n)]
    centre = src.mean(axis=1, keepdims=True)
    target = rng.uniform([0, image_size[1] * 0.4], image_size, (n, 1, 2))
    return src - centre + target

"""The simulated detector on edge cases."""

from __future__ import annotations

import numpy as np

from i24_sim.detector_model import simulate_detections
from i24_sim.scenario import DetectionConfig
from i24_sim.views import CameraView


def test_an_empty_view_gives_consistent_empty_arrays() -> None:
    """A camera that sees no vehicle: no false positive can be shaped, and every array has
    the same (zero) length (it once returned classes for false positives it did not make)."""
    empty = CameraView(np.zeros(0, int), np.zeros((0, 8, 2)), np.zeros(0, int),
                       np.zeros((0, 8, 2)), np.zeros(0), np.zeros(0), np.zeros(0),
                       np.zeros(0, np.int8))
    cfg = DetectionConfig(false_positives_per_frame=5.0)
    for seed in range(20):
        corners, classes, conf = simulate_detections(empty, np.zeros(0, np.uint8), cfg,
                                                     np.random.default_rng(seed), (960, 540))
        assert corners.shape == (0, 8, 2) and classes.shape == (0,) and conf.shape == (0,)

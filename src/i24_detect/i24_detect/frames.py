"""Network input: a frame and its rolling average (the seed's second image), 6 channels.

:class:`RollingAverage` keeps one camera's exponential average of past frames (time constant
``frames`` frames); :func:`network_input` resizes both to the model's scale and stacks them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["RollingAverage", "network_input", "vanishing_points"]


@dataclass
class RollingAverage:
    """Exponential moving average of one camera's frames (float32 BGR)."""

    frames: float = 50.0
    _mean: np.ndarray | None = field(default=None, repr=False)

    def update(self, frame: np.ndarray) -> np.ndarray:
        """Add a (H, W, 3) uint8 frame; return the average (uint8) including it."""
        f = frame.astype(np.float32)
        if self._mean is None or self._mean.shape != f.shape:
            self._mean = f
        else:
            self._mean += (f - self._mean) / self.frames
        return np.clip(self._mean + 0.5, 0, 255).astype(np.uint8)


def network_input(frame: np.ndarray, average: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(h, w, 6) uint8 of frame and average resized to ``size`` = (w, h)."""
    a = cv2.resize(frame, size, interpolation=cv2.INTER_AREA)
    b = cv2.resize(average, size, interpolation=cv2.INTER_AREA)
    return np.concatenate([a, b], axis=2)


def vanishing_points(p: np.ndarray, tangent: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """(3, 3) homogeneous image vanishing points of the road's length (``tangent``, state
    plane (2,)), width (its normal) and height (z) directions for camera matrix ``p`` (3, 4),
    in an image scaled by ``scale``."""
    t = np.asarray(tangent, np.float64) / np.linalg.norm(tangent)
    dirs = np.array([[t[0], t[1], 0, 0], [-t[1], t[0], 0, 0], [0, 0, 1.0, 0]])
    vps = (p @ dirs.T).T
    vps[:, :2] *= scale
    return vps / np.linalg.norm(vps, axis=1, keepdims=True)

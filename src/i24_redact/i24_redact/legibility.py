"""How much of a plate's characters a frame still shows: edge energy inside its quad.

A plate's characters are edges: dark strokes on a light plate.  The edge energy of a region
is the mean Sobel gradient magnitude of the grey image over the region's pixels (grey
levels per px).  A plate covered black has none inside (its cover reaches beyond it); one
that is only partly covered keeps the energy of the strokes left.  ``LEGIBLE_EDGE_ENERGY``
separates the two on the simulator's plates: the unredacted ones that are big enough to
carry characters (``MIN_PLATE_PX2``) exceed it, the road and the vehicles' bodies do not.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["LEGIBLE_EDGE_ENERGY", "MIN_PLATE_PX2", "edge_energy", "quad_areas"]

#: grey levels per px: above it a region shows strokes
LEGIBLE_EDGE_ENERGY = 40.0
#: px^2: smaller plates hold no characters at all (a 6-character plate needs ~4 px a glyph)
MIN_PLATE_PX2 = 24.0


def quad_areas(quads: np.ndarray) -> np.ndarray:
    """(K,) px^2 of quads (K, 4, 2) px."""
    x, y = quads[..., 0], quads[..., 1]
    return 0.5 * np.abs(np.sum(x * np.roll(y, -1, -1) - np.roll(x, -1, -1) * y, axis=-1))


def edge_energy(image: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """(K,) mean gradient magnitude (grey levels / px) of ``image`` (H, W, 3) uint8 inside
    each quad (K, 4, 2) px; 0 for a quad that covers no pixel centre."""
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY).astype(np.float32)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    magnitude = cv2.magnitude(gx, gy) / 4.0          # Sobel's 3x3 weights sum to 4
    h, w = grey.shape
    out = np.zeros(len(quads))
    for k, quad in enumerate(quads):
        x0, y0 = np.maximum(np.floor(quad.min(axis=0)).astype(int), 0)
        x1, y1 = np.minimum(np.ceil(quad.max(axis=0)).astype(int) + 1, (w, h))
        if x1 <= x0 or y1 <= y0:
            continue
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillConvexPoly(mask, np.round((quad - (x0, y0)) * 4).astype(np.int32), 1,
                           cv2.LINE_8, 2)
        inside = mask > 0
        if inside.any():
            out[k] = float(magnitude[y0:y1, x0:x1][inside].mean())
    return out

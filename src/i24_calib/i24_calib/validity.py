"""Reason codes of the validity masks every conversion returns (0 = valid)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

__all__ = ["Invalid", "describe", "first_reason"]


class Invalid(IntEnum):
    """Why a point or box was not converted.  Stored as uint8 arrays, 0 meaning valid."""

    OK = 0
    NONFINITE = 1          # NaN or inf in the input
    DEGENERATE = 2         # a box with (near) zero footprint area or non-positive size
    BEYOND_END = 3         # the closest point on the median is an end point of the spline
    TOO_FAR = 4            # farther from the median than the system's max offset
    BEYOND_CURVATURE = 5   # farther from the median than the local radius of curvature
    NO_CONVERGENCE = 6     # the closest-point refinement did not reach the tolerance
    NO_HOMOGRAPHY = 7      # the camera-side has no valid homography
    ABOVE_HORIZON = 8      # an image point whose ray does not meet the road plane
    AMBIGUOUS = 9          # distinct parts of the median are (within 0.01 ft) equally close
    ILL_CONDITIONED = 10   # the foot lies where the median bends too tightly (load report)


def first_reason(*reasons: np.ndarray) -> np.ndarray:
    """Combine reason arrays of equal shape: the first non-zero code wins (uint8)."""
    out = np.zeros(np.broadcast_shapes(*(r.shape for r in reasons)), dtype=np.uint8)
    for r in reasons:
        out = np.where(out == 0, r, out).astype(np.uint8)
    return out


def describe(reason: np.ndarray) -> dict[str, int]:
    """Counts per reason name, e.g. ``{"OK": 98, "TOO_FAR": 2}`` (zero counts omitted)."""
    codes, counts = np.unique(np.asarray(reason, dtype=np.uint8), return_counts=True)
    return {Invalid(int(c)).name: int(n) for c, n in zip(codes, counts, strict=True)}

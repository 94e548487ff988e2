"""Measurement: how much radial lens distortion do the real I-24 correspondences show?

Per camera-side with >= 30 correspondences (4K pixels <-> state plane ft), the homography
fit error (mean ft, plain DLT) with the raw pixels and with pixels undistorted by a one-term
radial model about the image centre, ``p_u = c + (p - c)(1 + k1 r^2)`` (r normalized by the
half diagonal), k1 chosen per side to minimize that error.  A lens with real barrel or
pincushion distortion shows a consistent k1 and a clear gain; these data show neither, so
the simulator renders through an ideal pinhole.

    .venv/bin/python bench/bench_distortion.py
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import minimize_scalar

from i24_calib.calibration import Calibration

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("I24_DATA_DIR", ROOT.parent / "shared" / "data")) / "i24"
WIDTH, HEIGHT = 3840, 2160
MIN_POINTS = 30


def fit_error_ft(image_pts: np.ndarray, state_pts: np.ndarray) -> float:
    """Mean state plane error (ft) of the least-squares homography image -> state."""
    h, _ = cv2.findHomography(image_pts, state_pts, 0)
    mapped = cv2.perspectiveTransform(image_pts[None].astype(np.float64), h)[0]
    return float(np.linalg.norm(mapped - state_pts, axis=1).mean())


def undistort(image_pts: np.ndarray, k1: float) -> np.ndarray:
    """One-term radial model about the image centre, r normalized by the half diagonal."""
    centre = np.array([WIDTH / 2, HEIGHT / 2])
    half_diagonal = np.hypot(WIDTH / 2, HEIGHT / 2)
    q = (image_pts - centre) / half_diagonal
    return centre + q * (1.0 + k1 * (q**2).sum(axis=1, keepdims=True)) * half_diagonal


def main() -> None:
    cal = Calibration.load(DATA / "calibration_P01_P40")
    rows = []
    for side in cal.sides.values():
        if side.image_pts is None or len(side.image_pts) < MIN_POINTS:
            continue
        img = side.image_pts.astype(np.float64)
        state = side.state_pts - side.state_pts.mean(axis=0)   # conditioning
        best = minimize_scalar(lambda k, img=img, state=state:
                               fit_error_ft(undistort(img, k), state),
                               bounds=(-0.6, 0.6), method="bounded")
        rows.append((fit_error_ft(img, state), best.fun, best.x))
    raw, fitted, k1 = np.array(rows).T
    q1, q3 = np.percentile(k1, [25, 75])
    print(f"{len(rows)} camera-sides with >= {MIN_POINTS} correspondences")
    print(f"mean homography fit error: {raw.mean():.3f} ft raw, {fitted.mean():.3f} ft with "
          f"the best k1 per side (median gain {100 * (1 - np.median(fitted / raw)):.1f} %)")
    print(f"k1: median {np.median(k1):+.4f}, IQR [{q1:+.4f}, {q3:+.4f}], "
          f"{100 * (k1 < 0).mean():.0f} % negative (barrel)")


if __name__ == "__main__":
    main()

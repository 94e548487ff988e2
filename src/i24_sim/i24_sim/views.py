"""What each camera sees in one frame: the truth boxes in its image, their visible fraction
(occlusion by nearer vehicles), and their range."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from i24_calib.pinhole import PinholeCamera

__all__ = ["CameraView", "project_view"]

#: Rasterization scale for the visibility masks (1/4 of the image resolution).
_MASK_SCALE = 0.25


@dataclass(frozen=True)
class CameraView:
    """What one camera frame shows, far to near.

    Attributes:
        drawn: (D,) indices into the frame's vehicles of every box in front of the camera and
            overlapping the image (what a render draws), far first.
        drawn_corners: (D, 8, 2) px of those boxes.
        rows: (M,) the truth boxes of the camera-sides: drawn boxes wholly inside the image
            whose reference x lies in the side's extent (``whole_frame``: every drawn box);
            ``corners``, ``depth``, ``range_ft``, ``visible`` and ``direction`` are (M,) /
            (M, 8, 2) for them.
        visible: (M,) fraction of the box's image hull (its part in the image) not hidden by
            nearer drawn boxes.
    """

    drawn: np.ndarray
    drawn_corners: np.ndarray
    rows: np.ndarray
    corners: np.ndarray
    depth: np.ndarray
    range_ft: np.ndarray
    visible: np.ndarray
    direction: np.ndarray


def _visible_fraction(corners: np.ndarray, width: int, height: int,
                      inside: np.ndarray) -> np.ndarray:
    """Per box (drawn far to near), the share of its hull pixels in the image that end up
    its own (a box cut by the image border is not hidden by it: ``inside`` (D,) False
    boxes count only their hull's part inside the image).

    OpenCV fills one convex polygon per box (there is no vectorized polygon fill); at a
    quarter of the image resolution this costs a few microseconds a box.
    """
    w, h = int(width * _MASK_SCALE), int(height * _MASK_SCALE)
    labels = np.zeros((h, w), dtype=np.int32)
    area = np.zeros(len(corners))
    pts = np.round(corners * _MASK_SCALE).astype(np.int32)
    frame = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float32)
    for i in range(len(corners)):
        hull = cv2.convexHull(pts[i])
        if inside[i]:
            area[i] = max(cv2.contourArea(hull), 1.0)
        else:
            cut, _ = cv2.intersectConvexConvex(hull.astype(np.float32), frame)
            area[i] = max(cut, 1.0)
        cv2.fillConvexPoly(labels, hull, i + 1)
    own = np.bincount(labels.ravel(), minlength=len(corners) + 1)[1:]
    return np.clip(own / area, 0.0, 1.0)


def project_view(camera: PinholeCamera, corners_world: np.ndarray, direction: np.ndarray,
                 x: np.ndarray, extent: dict[int, tuple[float, float, float, float]],
                 whole_frame: bool = False) -> CameraView:
    """Project the frame's state plane box corners (N, 8, 3) into ``camera``
    (``whole_frame``: every drawn box is a truth row, see ``DetectionConfig.whole_frame``)."""
    pix, depth = camera.project(corners_world)
    in_front = (depth > 1.0).all(axis=1)
    overlaps = (in_front & (pix[..., 0].max(axis=1) >= 0) & (pix[..., 1].max(axis=1) >= 0)
                & (pix[..., 0].min(axis=1) < camera.width)
                & (pix[..., 1].min(axis=1) < camera.height))
    drawn = np.flatnonzero(overlaps)
    drawn = drawn[np.argsort(-depth[drawn].mean(axis=1))]  # far first, nearest last
    corners = pix[drawn]
    inside = ((corners[..., 0] >= 0).all(axis=1) & (corners[..., 1] >= 0).all(axis=1)
              & (corners[..., 0] < camera.width).all(axis=1)
              & (corners[..., 1] < camera.height).all(axis=1))
    in_extent = np.zeros(len(drawn), dtype=bool)
    for d, (lo, hi, _, _) in extent.items():
        in_extent |= (direction[drawn] == d) & (x[drawn] >= lo) & (x[drawn] <= hi)
    truth = np.ones(len(drawn), bool) if whole_frame else inside & in_extent
    visible = _visible_fraction(corners, camera.width, camera.height, np.asarray(inside))[truth]
    rows = drawn[truth]
    ground = corners_world[rows, :4, :2].mean(axis=1)
    return CameraView(drawn, corners, rows, corners[truth], depth[rows].mean(axis=1),
                      np.linalg.norm(ground - camera.centre[:2], axis=1), visible,
                      direction[rows])

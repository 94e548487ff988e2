"""Pinhole cameras in state plane coordinates: P = K [R | t], and its road-plane H.

Used by the simulator (cameras on poles) and by tests that need an exactly consistent H / P
pair.  World frame: state plane x, y (ft) and z up (ft); camera frame: x right, y down,
z forward (OpenCV).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["PinholeCamera"]


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """A pinhole camera.

    Attributes:
        k: (3, 3) intrinsics (px).  r: (3, 3) world -> camera rotation.
        t: (3,) translation (ft): camera = r @ world + t.
        width, height: image size (px).
    """

    k: np.ndarray
    r: np.ndarray
    t: np.ndarray
    width: int = 960
    height: int = 540

    @classmethod
    def look_at(cls, position: np.ndarray, target: np.ndarray, focal_px: float,
                width: int = 960, height: int = 540, roll_rad: float = 0.0) -> PinholeCamera:
        """A camera at ``position`` (3,) ft looking at ``target`` (3,) ft, principal point at
        the image centre, image x to the right of the view direction."""
        pos, tgt = np.asarray(position, float), np.asarray(target, float)
        forward = (tgt - pos) / np.linalg.norm(tgt - pos)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        r = np.stack([right, down, forward])
        if roll_rad:
            c, s = np.cos(roll_rad), np.sin(roll_rad)
            r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ r
        k = np.array([[focal_px, 0, width / 2], [0, focal_px, height / 2], [0, 0, 1.0]])
        return cls(k, r, -r @ pos, width, height)

    @classmethod
    def from_p(cls, p: np.ndarray, width: int = 960, height: int = 540) -> PinholeCamera:
        """Decompose a 3x4 P into K, R, t (``cv2.decomposeProjectionMatrix``)."""
        k, r, c_h = cv2.decomposeProjectionMatrix(np.asarray(p, dtype=np.float64))[:3]
        centre = (c_h[:3] / c_h[3]).ravel()
        k = k / k[2, 2]
        return cls(k, r, -r @ centre, width, height)

    @property
    def centre(self) -> np.ndarray:
        """Camera centre in the world (3,) ft."""
        return -self.r.T @ self.t

    @property
    def p(self) -> np.ndarray:
        """(3, 4) state plane (x, y, z, 1) -> image, scaled so that P[2, 3] = 1."""
        p = self.k @ np.column_stack([self.r, self.t])
        return p / p[2, 3]

    @property
    def h(self) -> np.ndarray:
        """(3, 3) image -> road plane z = 0: inv(P[:, [0, 1, 3]]), H[2, 2] = 1."""
        h = np.linalg.inv(self.p[:, [0, 1, 3]])
        return h / h[2, 2]

    def project(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World (..., 3) ft -> image (..., 2) px and depth (...) ft (> 0 in front)."""
        q = np.asarray(xyz, dtype=np.float64)
        cam = q @ self.r.T + self.t
        pix = cam @ self.k.T
        return pix[..., :2] / pix[..., 2:3], cam[..., 2]

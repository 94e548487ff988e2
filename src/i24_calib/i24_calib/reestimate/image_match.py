"""SIFT + FLANN image-to-image homography between a background and the reference frame
(seed App. 2.2 steps 1-3), with sanity limits on translation, rotation and scale.

``G`` maps reference-frame pixels to pixels of the frame at time t.  An instant whose ``G``
breaks a limit is discarded (with the reason), never used silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from i24_msgs_py.errors import I24Error
from i24_msgs_py.settings import check_settings, setting

__all__ = ["ImageMatch", "MatchConfig", "MatchRejected", "SiftMatcher", "decompose_similarity"]


@dataclass(frozen=True)
class MatchConfig:
    """SIFT-FLANN parameters and the limits of an acceptable image-to-image homography.

    Attributes:
        n_features: SIFT keypoints per image (0 = all).  ratio: Lowe's ratio test.
        ransac_px: RANSAC reprojection threshold (px).  min_inliers: fewest RANSAC inliers.
        max_translation_px: largest shift of the image centre.  max_rotation_deg: largest
        in-plane rotation.  max_scale_change: largest |scale - 1|.  seed: OpenCV's random
        generator is reset to it before each match (FLANN's trees and RANSAC draw from it),
        so an instant's result does not depend on what ran before.
    """

    n_features: int = setting(4000, ge=0)
    ratio: float = setting(0.7, gt=0, lt=1)
    ransac_px: float = setting(2.0, gt=0)
    min_inliers: int = setting(40, ge=4)
    max_translation_px: float = setting(60.0, gt=0)
    max_rotation_deg: float = setting(3.0, gt=0)
    max_scale_change: float = setting(0.05, gt=0)
    seed: int = 0

    def __post_init__(self) -> None:
        check_settings(self, "match")


class MatchRejected(Exception):
    """The instant is discarded; ``reason`` is a short label for the counters."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclass(frozen=True)
class ImageMatch:
    """Attributes: g: (3, 3) reference px -> current px.  inliers: RANSAC inliers.
    translation_px, rotation_deg, scale: the similarity part of ``g`` at the image centre."""

    g: np.ndarray
    inliers: int
    translation_px: float
    rotation_deg: float
    scale: float


def decompose_similarity(g: np.ndarray, centre: np.ndarray) -> tuple[float, float, float]:
    """Shift of ``centre`` (px), rotation (deg) and scale of ``g``'s local linear part there."""
    c = np.append(centre, 1.0)
    m = g @ c
    moved = m[:2] / m[2]
    jac = (g[:2, :2] * m[2] - np.outer(m[:2], g[2, :2])) / m[2] ** 2
    scale = float(np.sqrt(abs(np.linalg.det(jac))))
    rotation = float(np.degrees(np.arctan2(jac[1, 0] - jac[0, 1], jac[0, 0] + jac[1, 1])))
    return float(np.linalg.norm(moved - centre)), rotation, scale


class SiftMatcher:
    """Matches frames against one reference frame (its keypoints computed once)."""

    def __init__(self, reference: np.ndarray, config: MatchConfig | None = None,
                 mask: np.ndarray | None = None) -> None:
        self.config = config or MatchConfig()
        self._sift = cv2.SIFT_create(nfeatures=self.config.n_features)  # type: ignore[attr-defined]
        self._flann = cv2.FlannBasedMatcher({"algorithm": 1, "trees": 5}, {"checks": 50})
        self._mask = mask
        self._shape = reference.shape[:2]
        self._ref_kp, self._ref_desc = self._detect(reference)
        if self._ref_desc is None or len(self._ref_kp) < self.config.min_inliers:
            raise I24Error(f"reference frame: only {len(self._ref_kp)} SIFT keypoints "
                           f"(need {self.config.min_inliers}); is it blank?")

    def _detect(self, image: np.ndarray):
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        return self._sift.detectAndCompute(gray, self._mask)

    def match(self, image: np.ndarray) -> ImageMatch:
        """``G`` from the reference to ``image``; raises :class:`MatchRejected`."""
        cfg = self.config
        if image.shape[:2] != self._shape:
            raise MatchRejected("wrong_size", f"{image.shape[:2]} vs {self._shape}")
        cv2.setRNGSeed(cfg.seed)
        kp, desc = self._detect(image)
        if desc is None or len(kp) < cfg.min_inliers:
            raise MatchRejected("few_keypoints", f"{0 if desc is None else len(kp)}")
        pairs = self._flann.knnMatch(self._ref_desc, desc, k=2)
        good = [m for m, *rest in pairs if rest and m.distance < cfg.ratio * rest[0].distance]
        if len(good) < cfg.min_inliers:
            raise MatchRejected("few_matches", f"{len(good)} < {cfg.min_inliers}")
        src = np.array([self._ref_kp[m.queryIdx].pt for m in good], np.float32)
        dst = np.array([kp[m.trainIdx].pt for m in good], np.float32)
        g, mask = cv2.findHomography(src, dst, cv2.RANSAC, cfg.ransac_px)
        n_in = 0 if mask is None else int(mask.sum())
        if g is None or n_in < cfg.min_inliers:
            raise MatchRejected("few_inliers", f"{n_in} < {cfg.min_inliers}")
        centre = np.array([self._shape[1] / 2.0, self._shape[0] / 2.0])
        shift, rot, scale = decompose_similarity(g / g[2, 2], centre)
        if shift > cfg.max_translation_px:
            raise MatchRejected("translation_limit", f"{shift:.1f} px")
        if abs(rot) > cfg.max_rotation_deg:
            raise MatchRejected("rotation_limit", f"{rot:.2f} deg")
        if abs(scale - 1.0) > cfg.max_scale_change:
            raise MatchRejected("scale_limit", f"{scale:.3f}")
        return ImageMatch(g / g[2, 2], n_in, shift, rot, scale)

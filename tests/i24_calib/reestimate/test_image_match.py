"""SIFT-FLANN image-to-image homography: recovery and the sanity limits."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from i24_calib.reestimate.image_match import (
    MatchConfig,
    MatchRejected,
    SiftMatcher,
    decompose_similarity,
)
from i24_msgs_py.errors import I24Error

W, H = 480, 270


@pytest.fixture(scope="module")
def texture() -> np.ndarray:
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.normal(128, 60, (H, W)), (0, 0), 2.0)
    img = np.clip(noise, 0, 255).astype(np.uint8)
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)


def _warp(img: np.ndarray, g: np.ndarray) -> np.ndarray:
    return cv2.warpPerspective(img, g, (W, H), borderMode=cv2.BORDER_REFLECT)


def _rotation(deg: float, shift: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    m = cv2.getRotationMatrix2D((W / 2, H / 2), deg, 1.0)
    m[:, 2] += shift
    return np.vstack([m, [0, 0, 1]])


def test_recovers_a_small_motion(texture: np.ndarray) -> None:
    g_true = _rotation(0.5, (4.0, -3.0))
    match = SiftMatcher(texture).match(_warp(texture, g_true))
    pts = np.array([[50.0, 40], [400, 60], [240, 200], [30, 250]])
    moved = cv2.perspectiveTransform(pts[None], match.g)[0]
    want = cv2.perspectiveTransform(pts[None], g_true)[0]
    assert np.abs(moved - want).max() < 0.3
    assert match.translation_px == pytest.approx(5.0, abs=0.2)
    assert match.rotation_deg == pytest.approx(-0.5, abs=0.05)  # image y points down


@pytest.mark.parametrize(("g", "reason"), [
    (_rotation(0.0, (80.0, 0.0)), "translation_limit"),
    (_rotation(6.0), "rotation_limit"),
])
def test_limits_discard_the_instant(texture: np.ndarray, g: np.ndarray, reason: str) -> None:
    with pytest.raises(MatchRejected) as info:
        SiftMatcher(texture).match(_warp(texture, g))
    assert info.value.reason == reason


def test_scale_limit(texture: np.ndarray) -> None:
    s = np.array([[1.08, 0, -W * 0.04], [0, 1.08, -H * 0.04], [0, 0, 1]])
    with pytest.raises(MatchRejected) as info:
        SiftMatcher(texture).match(_warp(texture, s))
    assert info.value.reason == "scale_limit"


def test_blank_and_low_contrast_frames(texture: np.ndarray) -> None:
    with pytest.raises(MatchRejected) as info:
        SiftMatcher(texture).match(np.full_like(texture, 120))
    assert info.value.reason in ("few_keypoints", "few_matches")
    with pytest.raises(MatchRejected):
        SiftMatcher(texture).match(texture[: H // 2])
    with pytest.raises(I24Error, match="blank"):
        SiftMatcher(np.full_like(texture, 120))


def test_decompose_similarity_of_a_pure_rotation() -> None:
    shift, rot, scale = decompose_similarity(_rotation(2.0), np.array([W / 2, H / 2]))
    assert shift == pytest.approx(0.0, abs=1e-9)
    assert abs(rot) == pytest.approx(2.0)
    assert scale == pytest.approx(1.0)


def test_config_validation() -> None:
    with pytest.raises(I24Error, match="ratio"):
        MatchConfig(ratio=1.2)
    with pytest.raises(I24Error, match="min_inliers"):
        MatchConfig(min_inliers=2)

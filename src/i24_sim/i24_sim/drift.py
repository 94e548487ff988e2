"""Cameras over time: poles sway (the seed's "sunflower effect"), so every camera's true P(t)
drifts from the reference calibration annotators fitted at the start.

Per pole, a small world-frame rotation,
``delta(t) = tilt_rate * t * a + fluctuation * sum_k b_k sin(2 pi t / T_k + phi_k)``
(a, b_k random unit axes, T_k around the configured period), is shared by every camera on
the pole.  With ``pivot: camera`` it turns each camera about its own centre (the road
plane's image map stays an exact homography of the reference); with ``pivot: base`` the
pole leans about its foot, so a camera 110 ft up also moves by 110 ft x the angle and
objects above the road shift against it (parallax).  The reference H is fitted to the true
P(0)'s images of lane-marking corners plus pixel noise, as an annotator would.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from i24_calib.homography import fit_homography
from i24_calib.pinhole import PinholeCamera
from i24_calib.refit import rebuild_p
from i24_sim.geometry import SimCamera, Site
from i24_sim.scenario import DriftConfig

__all__ = ["DriftModel", "PoleSway", "ReferenceSide", "reference_calibration",
           "rotation_matrices"]

_N_HARMONICS = 3


@dataclass(frozen=True)
class PoleSway:
    """Rotation-vector model of one pole: ``rotvec(t) = rate * t + sum amp_k sin(w_k t + ph_k)``.

    Attributes:
        rate: (3,) rad/s.  amps: (K, 3) rad.  omegas: (K,) rad/s.  phases: (K,) rad.
    """

    rate: np.ndarray
    amps: np.ndarray
    omegas: np.ndarray
    phases: np.ndarray

    def rotvec(self, t: float) -> np.ndarray:
        """(3,) rotation vector (rad) at ``t`` s after the start."""
        wave = np.sin(self.omegas * t + self.phases) - np.sin(self.phases)  # 0 at t = 0
        return self.rate * t + (self.amps * wave[:, None]).sum(axis=0)

    def rotvecs(self, times: np.ndarray) -> np.ndarray:
        """(F, 3) rotation vectors (rad) at the (F,) ``times`` s (:meth:`rotvec` at each)."""
        t = np.asarray(times, np.float64)[:, None]
        wave = np.sin(self.omegas * t + self.phases) - np.sin(self.phases)       # (F, K)
        return self.rate * t + wave @ self.amps


@dataclass(frozen=True)
class ReferenceSide:
    """A camera-side's reference calibration and the labels it was fitted to.

    Attributes:
        h: (3, 3) image px -> state plane ft.  p: (3, 4).
        image_pts: (N, 2) px, the annotator's clicks on the lane-dash corners at t = 0.
        state_pts: (N, 2) state plane ft of those corners.
    """

    h: np.ndarray
    p: np.ndarray
    image_pts: np.ndarray
    state_pts: np.ndarray


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    v[:, 2] *= 0.3  # poles lean more than they twist
    return v / np.linalg.norm(v, axis=1, keepdims=True)


class DriftModel:
    """True P(t) of every camera: its rest pose rotated by its pole's sway."""

    def __init__(self, site: Site, cfg: DriftConfig, seed: int) -> None:
        rng = np.random.default_rng([seed, 24])
        self.cameras = {c.camera_id: c for c in site.cameras}
        self.pivot = cfg.pivot
        self.sway: dict[int, PoleSway] = {}
        for pole in sorted({c.pole for c in site.cameras}):
            periods = cfg.fluctuation_period_s * rng.uniform(0.6, 1.6, _N_HARMONICS)
            self.sway[pole] = PoleSway(
                rate=_unit(rng, 1)[0] * cfg.tilt_rad_per_hour / 3600.0,
                amps=_unit(rng, _N_HARMONICS) * cfg.fluctuation_rad / np.sqrt(_N_HARMONICS),
                omegas=2 * np.pi / periods, phases=rng.uniform(0, 2 * np.pi, _N_HARMONICS))

    def camera(self, camera_id: str, t: float) -> PinholeCamera:
        """The pinhole camera ``camera_id`` at ``t`` s after the start."""
        sim: SimCamera = self.cameras[camera_id]
        rest = sim.camera
        rot = cv2.Rodrigues(self.sway[sim.pole].rotvec(t))[0]
        r = rest.r @ rot.T  # the camera turned with its pole
        centre = rest.centre
        if self.pivot == "base":  # the pole (and its camera) leans about its foot
            foot = np.array([centre[0], centre[1], 0.0])
            centre = foot + rot @ (centre - foot)
        return PinholeCamera(rest.k, r, -r @ centre, rest.width, rest.height)

    def p(self, camera_id: str, t: float) -> np.ndarray:
        return self.camera(camera_id, t).p

    def poses(self, camera_id: str, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``camera_id``'s extrinsics at the (F,) ``times`` s: rotations (F, 3, 3) and
        translations (F, 3) (camera = R @ world + t), as :meth:`camera` at each time."""
        sim: SimCamera = self.cameras[camera_id]
        rest = sim.camera
        rot = rotation_matrices(self.sway[sim.pole].rotvecs(times))         # (F, 3, 3)
        r = np.einsum("ij,fkj->fik", rest.r, rot)                            # rest.r @ rot.T
        centre = np.broadcast_to(rest.centre, (len(rot), 3))
        if self.pivot == "base":
            foot = np.array([rest.centre[0], rest.centre[1], 0.0])
            centre = foot + np.einsum("fij,j->fi", rot, rest.centre - foot)
        return r, -np.einsum("fij,fj->fi", r, centre)


def rotation_matrices(rotvecs: np.ndarray) -> np.ndarray:
    """Rodrigues' formula vectorized: (F, 3) rotation vectors (rad) -> (F, 3, 3)."""
    v = np.asarray(rotvecs, np.float64)
    theta = np.linalg.norm(v, axis=1)
    small = theta < 1e-12
    axis = v / np.where(small, 1.0, theta)[:, None]
    kx = np.zeros((len(v), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    kx -= kx.transpose(0, 2, 1)
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def _marking_points(site: Site, cam: SimCamera, direction: int) -> np.ndarray:
    """State plane corners of the lane dashes (10 ft every 40 ft) inside the camera-side view."""
    lo, hi, _, _ = cam.extent[direction]
    starts = np.arange(np.ceil(lo / 40.0) * 40.0, hi - 10.0, 40.0)
    ys = direction * (12.0 + site.lane_width * np.arange(1, site.lanes))
    x = np.concatenate([starts, starts + 10.0])
    gx, gy = np.meshgrid(x, ys)
    state, _ = site.roadway.roadway_to_state(gx.ravel(), gy.ravel())
    return state


def reference_calibration(site: Site, drift: DriftModel, noise_px: float,
                          seed: int) -> dict[tuple[str, int], ReferenceSide]:
    """``{(camera_id, direction): ReferenceSide}`` fitted to noisy lane-marking clicks on P(0).

    The clicks and their state plane corners are kept: they are the labels that homography
    re-estimation rediscovers later (App. 2.2)."""
    rng = np.random.default_rng([seed, 7])
    out = {}
    for cam in site.cameras:
        true0 = drift.camera(cam.camera_id, 0.0)
        for direction in sorted(cam.extent):
            ground = _marking_points(site, cam, direction)
            pix, depth = true0.project(np.column_stack([ground, np.zeros(len(ground))]))
            keep = depth > 0
            if keep.sum() < 6:
                continue
            clicks = pix[keep] + noise_px * rng.standard_normal(pix[keep].shape)
            fit = fit_homography(clicks, ground[keep])
            heights = np.linspace(3.0, 15.0, keep.sum())
            out[(cam.camera_id, direction)] = ReferenceSide(
                fit.h, rebuild_p(fit.h_inv, true0.p, ground[keep], heights), clicks,
                ground[keep])
    return out

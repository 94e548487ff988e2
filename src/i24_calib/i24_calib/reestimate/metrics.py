"""Drift and fitness metrics of homographies (seed App. 3, as we read it).

All compare point mappings with the set operator ``E_S(f, g) = mean_{s in S} |f(s) - g(s)|``
(:func:`set_error`), in the state plane (ft, over image points) or the image (px, over state
plane points):

* fitness: a homography against the correspondences it was fitted to;
* SubDrift I: the reference against an instant's re-estimate, on that instant's rediscovered
  points: how far the camera has drifted, observable without truth;
* SubDrift II (the re-estimation SubDrift): a method's homography at the instant against the
  instant's re-estimate, on the same points;
* Full Drift: a homography against the true one, over the camera-side's whole roadway region
  (``region_points``) -- needs the truth, i.e. the simulator's true P(t).
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from i24_calib.calibration import CameraSide
from i24_calib.homography import apply_homography
from i24_calib.roadway import RoadwaySystem
from i24_msgs_py.errors import I24Error

__all__ = ["Drift", "TrueCameras", "drift_between", "fitness", "full_drift", "region_points",
           "set_error", "subdrift_i", "subdrift_ii"]

Mapping = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Drift:
    """A pair of errors: state plane ft and image px."""

    ft: float
    px: float


def set_error(f: Mapping, g: Mapping, points: np.ndarray) -> float:
    """``E_S(f, g)``: mean Euclidean distance between ``f(s)`` and ``g(s)`` over S (N, 2)."""
    pts = np.asarray(points, np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return float("nan")
    return float(np.linalg.norm(f(pts) - g(pts), axis=1).mean())


def _map(h: np.ndarray) -> Mapping:
    return lambda pts: apply_homography(h, pts)[0]


def drift_between(h_a: np.ndarray, h_b: np.ndarray, image_pts: np.ndarray,
                  state_pts: np.ndarray) -> Drift:
    """State plane E over ``image_pts`` (ft) and image E of the inverses over ``state_pts``."""
    return Drift(set_error(_map(h_a), _map(h_b), image_pts),
                 set_error(_map(np.linalg.inv(h_a)), _map(np.linalg.inv(h_b)), state_pts))


def fitness(h: np.ndarray, image_pts: np.ndarray, state_pts: np.ndarray) -> Drift:
    """Mean error of ``h`` on correspondences (N, 2) px <-> (N, 2) ft, both ways."""
    img = np.asarray(image_pts, np.float64).reshape(-1, 2)
    st = np.asarray(state_pts, np.float64).reshape(-1, 2)
    return Drift(float(np.linalg.norm(apply_homography(h, img)[0] - st, axis=1).mean()),
                 float(np.linalg.norm(apply_homography(np.linalg.inv(h), st)[0] - img,
                                      axis=1).mean()))


def subdrift_i(h_ref: np.ndarray, instant_h: np.ndarray, image_pts: np.ndarray,
               state_pts: np.ndarray) -> Drift:
    """SubDrift I: the reference against an instant's re-estimate, on that instant's
    rediscovered points (image px (K, 2), state plane ft (K, 2))."""
    return drift_between(h_ref, instant_h, image_pts, state_pts)


def subdrift_ii(h_method: np.ndarray, instant_h: np.ndarray, image_pts: np.ndarray,
                state_pts: np.ndarray) -> Drift:
    """SubDrift II (re-estimation SubDrift): a method's homography at an instant against
    that instant's re-estimate, on its points."""
    return drift_between(h_method, instant_h, image_pts, state_pts)


def region_points(side: CameraSide, roadway: RoadwaySystem, nx: int = 25,
                  ny: int = 5) -> np.ndarray:
    """(nx * ny, 2) state plane ft: a grid over the side's roadway extent (its lanes)."""
    if side.extent is None:
        raise I24Error(f"{side.name}: no roadway extent to evaluate drift over")
    x0, x1, y0, y1 = side.extent
    gx, gy = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
    state, _ = roadway.roadway_to_state(gx.ravel(), gy.ravel())
    return state


def full_drift(h: np.ndarray, p_true: np.ndarray, region: np.ndarray) -> Drift:
    """``h`` against the true road-plane homography of ``p_true`` (3, 4) over ``region``."""
    h_true = np.linalg.inv(p_true[:, [0, 1, 3]])
    pix = apply_homography(np.linalg.inv(h_true), region)[0]
    return drift_between(h, h_true, pix, region)


@dataclass(frozen=True, eq=False)
class TrueCameras:
    """The simulator's true P per camera and frame (``truth.npz``).

    Attributes:
        camera_ids: (C,).  p: (C, F, 3, 4).  stamps_ns: (F,) frame stamps.
    """

    camera_ids: tuple[str, ...]
    p: np.ndarray
    stamps_ns: np.ndarray

    @classmethod
    def load(cls, bag: str | Path) -> TrueCameras:
        path = Path(bag) / "truth.npz"
        try:
            with np.load(path, allow_pickle=False) as z:
                p, fps, start = z["true_p"], float(z["fps"]), int(z["start_ns"])
                cams = tuple(str(c) for c in z["camera_ids"])
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise I24Error(f"{path}: no true cameras ({exc}); drift against truth needs a "
                           "simulated bag") from None
        stamps = start + np.round(np.arange(p.shape[1]) * 1e9 / fps).astype(np.int64)
        return cls(cams, p, stamps)

    def at(self, camera_id: str, frame: int) -> np.ndarray:
        return self.p[self.camera_ids.index(camera_id), frame]

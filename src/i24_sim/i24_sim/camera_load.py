"""A synthetic load for the live graph: N cameras of the built-in road, each with one frame
of boxes to publish again and again (``bench/bench_graph.py``, the graph tests).

The cameras are the built-in site's (3 per pole, poles 600 ft apart, both directions); the
calibration is their reference fit, written where the graph's nodes can load it.  Each
camera's frame holds ``boxes`` vehicles spread over the camera's field of view on both sides
of the road, projected through the calibration (so every box projects back inside it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.errors import ConfigError
from i24_sim.drift import DriftModel
from i24_sim.scenario import load_scenario
from i24_sim.site_setup import reference_for, site_for

__all__ = ["CameraLoad", "camera_load"]

_POLE_SPACING_FT = 600.0
_ROAD_MARGIN_FT = 2400.0
_LANES_FT = np.array([18.0, 30.0, 42.0, 54.0])     # lane centres, |y| ft
_SIZE_FT = (15.0, 6.0, 5.0)                         # length, width, height


@dataclass(frozen=True)
class CameraLoad:
    """The cameras' calibration and one frame of boxes per camera.

    Attributes:
        calibration: every camera-side of the road.
        corners: camera id -> (B, 8, 2) float32 px, the camera's boxes.
        classes: (B,) uint8 class ids, the same for every camera.
    """

    calibration: Calibration
    corners: dict[str, np.ndarray]
    classes: np.ndarray

    @property
    def camera_ids(self) -> list[str]:
        return sorted(self.corners)


def camera_load(n_cameras: int, boxes: int = 20, seed: int = 0,
                undefined_sides: tuple[str, ...] = ()) -> CameraLoad:
    """``n_cameras`` cameras (poles of 3) with ``boxes`` boxes each; ``undefined_sides``:
    camera-sides without a homography (App. 8), e.g. ``("P01C01_EB",)``."""
    if n_cameras < 1 or boxes < 1:
        raise ConfigError(f"camera_load: n_cameras ({n_cameras}) and boxes ({boxes}) must be "
                          ">= 1")
    poles = math.ceil(n_cameras / 3)
    scenario = load_scenario(
        road={"poles": poles, "length_ft": _POLE_SPACING_FT * poles + _ROAD_MARGIN_FT},
        artifacts={"undefined_sides": list(undefined_sides)})
    site = site_for(scenario)
    cal = reference_for(site, scenario, DriftModel(site, scenario.drift, seed), seed)
    rng = np.random.default_rng(seed)
    corners = {}
    length, width, height = _SIZE_FT
    for cam in site.cameras[:n_cameras]:
        direction = rng.choice([1, -1], boxes)
        x = np.empty(boxes)
        for d in (1, -1):
            x0, x1, _, _ = cam.extent[d]
            sel = direction == d
            x[sel] = rng.uniform(x0 + length, x1 - 2 * length, sel.sum())
        y = direction * rng.choice(_LANES_FT, boxes)
        frame = np.zeros((boxes, 8, 2))
        for d in (1, -1):   # each side's boxes through that side's P
            sel = direction == d
            side = cal.sides[f"{cam.camera_id}_{'EB' if d > 0 else 'WB'}"]
            p = side.p if side.valid else cal.sides[
                f"{cam.camera_id}_{'WB' if d > 0 else 'EB'}"].p
            frame[sel] = _image_corners(cal, p, x[sel], y[sel], direction[sel])
        corners[cam.camera_id] = frame.astype(np.float32)
    return CameraLoad(cal, corners, rng.integers(0, 3, boxes).astype(np.uint8))


def _image_corners(cal: Calibration, p: np.ndarray, x: np.ndarray, y: np.ndarray,
                   direction: np.ndarray) -> np.ndarray:
    from i24_calib.boxes import roadway_to_state_corners, state_corners_to_image

    n = len(x)
    length, width, height = _SIZE_FT
    state, _ = roadway_to_state_corners(x, y, np.full(n, length), np.full(n, width),
                                        np.full(n, height), direction, cal.roadway)
    return state_corners_to_image(state, p)

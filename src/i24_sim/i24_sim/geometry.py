"""The scene's fixed geometry: the roadway system, lanes, poles and their cameras.

Two sources:

* :func:`builtin_site`: a curved two-direction freeway made by code (an S-curve of the
  configured radius), 4 lanes of 12 ft per direction outside yellow lines 10 ft from the
  median, poles every ~600 ft beside the WB shoulder carrying 3 cameras 110 ft up, each a
  pinhole camera; coordinates near real EPSG:2274 values of I-24.
* :func:`calibration_site`: the real median of a calibration folder and the named cameras'
  stored P, decomposed into K, R, t.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from i24_calib.calibration import Calibration
from i24_calib.curve import MedianCurve
from i24_calib.pinhole import PinholeCamera
from i24_calib.roadway import RoadwaySystem
from i24_calib.yellow import YellowLineOffsets
from i24_sim.scenario import RoadConfig, ScenarioError

__all__ = ["SimCamera", "Site", "builtin_site", "calibration_site", "lane_centres"]

#: Near the real I-24 median's start, heading south-east like it (EPSG:2274 ft).
ORIGIN_FT = (1_771_000.0, 625_800.0)
HEADING_RAD = np.deg2rad(-44.0)
POLE_OFFSET_FT = -80.0          # poles beside the WB shoulder, as on I-24
CAMERA_SPREAD_FT = 250.0        # along-road spacing of one pole's camera aim points
MAX_RANGE_FT = 600.0            # farthest road a camera-side covers (horizontal distance)
_POLE_RANGE = re.compile(r"P(\d{2})-P(\d{2})")


@dataclass(frozen=True, eq=False)
class SimCamera:
    """A camera of the scene at time 0.

    Attributes:
        camera_id: ``P01C01``.  pole: pole number.  camera: the pinhole model at rest.
        extent: {+1: (xmin, xmax, ymin, ymax), -1: ...} roadway extent seen per direction.
    """

    camera_id: str
    pole: int
    camera: PinholeCamera
    extent: dict[int, tuple[float, float, float, float]]


@dataclass(frozen=True, eq=False)
class Site:
    """Roadway system, lane layout and cameras.

    Attributes:
        roadway: the roadway coordinate system.  x_range: (start, end) ft of the road.
        lanes: lanes per direction.  lane_width: ft.  cameras: the cameras.
    """

    roadway: RoadwaySystem
    x_range: tuple[float, float]
    lanes: int
    lane_width: float
    cameras: tuple[SimCamera, ...]

    @property
    def camera_ids(self) -> list[str]:
        return [c.camera_id for c in self.cameras]

    @property
    def covered_x(self) -> tuple[float, float]:
        """Roadway x range seen by at least one camera (ft)."""
        xs = [e[d][k] for c in self.cameras for d in (1, -1) if d in (e := c.extent)
              for k in (0, 1)]
        return (min(xs), max(xs))


def lane_centres(lanes: int, lane_width: float, yellow: float = 12.0) -> np.ndarray:
    """|y| of the lane centres outside the yellow line (corrected roadway ft), inner first."""
    return yellow + lane_width * (np.arange(lanes) + 0.5)


def _s_curve(length: float, radius: float, ds: float = 1.0) -> MedianCurve:
    """Arc-length curve with curvature sin(2 pi s / length) / radius."""
    s = np.arange(0.0, length + ds / 2, ds)
    kappa = np.sin(2 * np.pi * s / length) / radius
    heading = HEADING_RAD + np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1])
                                                             * ds)])
    tangents = np.column_stack([np.cos(heading), np.sin(heading)])
    steps = 0.5 * (tangents[1:] + tangents[:-1]) * ds
    points = np.asarray(ORIGIN_FT) + np.concatenate([[[0.0, 0.0]], np.cumsum(steps, axis=0)])
    return MedianCurve(points, tangents, ds=ds)


def _extent(cam: PinholeCamera, roadway: RoadwaySystem, x_range: tuple[float, float],
            lanes: int, lane_width: float) -> dict[int, tuple[float, float, float, float]]:
    """Roadway box of the lane area in view (in the image, in front), per direction."""
    out = {}
    half = 12.0 + lanes * lane_width
    xs = np.arange(x_range[0], x_range[1], 5.0)
    for d in (1, -1):
        ys = d * np.linspace(12.0, half, 9)
        gx, gy = np.meshgrid(xs, ys)
        state, _ = roadway.roadway_to_state(gx.ravel(), gy.ravel())
        pix, depth = cam.project(np.column_stack([state, np.zeros(len(state))]))
        near = np.linalg.norm(state - cam.centre[:2], axis=1) <= MAX_RANGE_FT
        seen = (near & (depth > 0) & (pix[:, 0] >= 0) & (pix[:, 0] < cam.width) & (pix[:, 1] >= 0)
                & (pix[:, 1] < cam.height))
        if seen.any():
            x_seen, y_seen = gx.ravel()[seen], gy.ravel()[seen]
            out[d] = (float(x_seen.min()), float(x_seen.max()), float(y_seen.min()),
                      float(y_seen.max()))
    return out


def builtin_site(cfg: RoadConfig) -> Site:
    """The embedded default geometry (see the module docstring)."""
    curve = _s_curve(cfg.length_ft, cfg.curve_radius_ft)
    n = int(curve.u_max // 5) + 1
    yellow = YellowLineOffsets(0.0, 5.0, np.full(n, cfg.yellow_offset_ft),
                               np.full(n, cfg.yellow_offset_ft))
    roadway = RoadwaySystem(curve, eb_side=-1, yellow=yellow)
    x_range = (0.0, float(curve.u_max))
    span = (cfg.poles - 1) * cfg.pole_spacing_ft
    first = 0.5 * (cfg.length_ft - span)
    cameras = []
    for p in range(cfg.poles):
        x_pole = first + p * cfg.pole_spacing_ft
        base, _ = roadway.roadway_to_state(np.array([x_pole]), np.array([POLE_OFFSET_FT]))
        for c in range(cfg.cameras_per_pole):
            aim_x = x_pole + (c - (cfg.cameras_per_pole - 1) / 2) * CAMERA_SPREAD_FT
            target, _ = roadway.roadway_to_state(np.array([aim_x]), np.array([10.0]))
            cam = PinholeCamera.look_at(np.array([*base[0], cfg.camera_height_ft]),
                                        np.array([*target[0], 0.0]),
                                        cfg.focal_px, cfg.image_width, cfg.image_height)
            cam_id = f"P{p + 1:02d}C{c + 1:02d}"
            cameras.append(SimCamera(cam_id, p + 1, cam,
                                     _extent(cam, roadway, x_range, cfg.lanes,
                                             cfg.lane_width_ft)))
    return Site(roadway, x_range, cfg.lanes, cfg.lane_width_ft, tuple(cameras))


def _camera_names(entries: tuple[str, ...], cal: Calibration, where: str) -> list[str]:
    """``road.cameras`` with pole ranges (``P01-P40``) expanded to the cameras of those
    poles that have a valid homography, in order, each name once."""
    valid = sorted({s.camera_id for s in cal.sides.values() if s.valid})
    names: list[str] = []
    for entry in entries:
        span = _POLE_RANGE.fullmatch(entry)
        if span is None:
            names.append(entry)
            continue
        lo, hi = int(span[1]), int(span[2])
        found = [c for c in valid if c[1:3].isdigit() and lo <= int(c[1:3]) <= hi]
        if not found:
            raise ScenarioError(f"road.cameras: {entry} matches no camera with a valid "
                                f"homography in {where}")
        names += found
    return list(dict.fromkeys(names))


def calibration_site(cfg: RoadConfig) -> Site:
    """The real median and the named cameras of a calibration folder (``road.cameras``)."""
    cal = Calibration.load(cfg.calibration)
    cameras = []
    for cam_id in _camera_names(cfg.cameras, cal, cfg.calibration):
        sides = [s for s in cal.sides.values() if s.camera_id == cam_id and s.valid]
        if not sides:
            raise ScenarioError(f"road.cameras: {cam_id} is not in the calibration "
                                f"{cfg.calibration} (or has no valid homography)")
        scale = cfg.image_width / 3840.0  # the I-24 calibration is in 4K pixels
        cam = PinholeCamera.from_p(sides[0].scaled(scale).p, cfg.image_width, cfg.image_height)
        pole = int(cam_id[1:3]) if cam_id[1:3].isdigit() else 0
        cameras.append((cam_id, pole, cam))
    x_range = (cal.roadway.curve.u_min, cal.roadway.curve.u_max)
    if cfg.x_max_ft > 0:
        if cfg.x_max_ft <= x_range[0]:
            raise ScenarioError(f"road.x_max_ft: {cfg.x_max_ft:g} is before the road's start "
                                f"({x_range[0]:g} ft)")
        x_range = (x_range[0], min(x_range[1], cfg.x_max_ft))
    built = tuple(SimCamera(i, p, c, _extent(c, cal.roadway, x_range, cfg.lanes,
                                              cfg.lane_width_ft)) for i, p, c in cameras)
    return Site(cal.roadway, x_range, cfg.lanes, cfg.lane_width_ft, built)

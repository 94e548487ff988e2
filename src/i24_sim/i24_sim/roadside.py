"""Roadside structures above the road plane and the shadows they cast, for camera frames.

The road surface alone is a plane, so any camera motion maps it by an exact homography and
an image matcher (SIFT-FLANN) recovers a drifted camera to the reference fit's own error.
Real views also hold things that stand up from the road, and the sun that makes the poles
lean also moves their shadows:

* sound-wall panels beyond the EB shoulder (``WALL_HEIGHT_FT``, panels of varied concrete
  grey with dark seams: corners a matcher keys on);
* light poles in the median and beyond the EB shoulder (``LIGHT_POLE_FT`` tall), each a
  thin prism with a lamp arm;
* their shadows on the ground, cast along the sun's direction, which turns by
  ``sun_deg_per_hour`` of azimuth (Earth's rotation: 15 deg/h).

When a pole leans about its foot (``drift.pivot: base``) these shift against the road
(parallax), and their shadows move over it; features on either pull an image-to-image
homography away from the road plane's.  Lane-marking rediscovery uses only the markings.
Units: state plane ft, z up; angles in degrees where configured.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from i24_calib.pinhole import PinholeCamera
from i24_sim.geometry import SimCamera, Site
from i24_sim.scenario import RenderConfig

__all__ = ["Roadside", "draw_roadside", "make_roadside", "project_quads", "shadow_quads",
           "sun_direction", "vertical_quads"]

WALL_OFFSET_FT = 15.0     # sound wall beyond the EB edge line
WALL_HEIGHT_FT = 14.0
PANEL_FT = 8.0
LIGHT_POLE_FT = 40.0
LIGHT_POLE_EVERY_FT = 160.0
LIGHT_POLE_WIDTH_FT = 1.2
SHADOW_GAIN = 0.55        # ground brightness inside a shadow
_MARGIN_FT = 150.0


@dataclass(frozen=True, eq=False)
class Roadside:
    """Vertical quads standing on the ground near one camera.

    Attributes:
        quads: (K, 4, 3) corners (bottom-a, bottom-b, top-b, top-a) in state plane ft.
        colours: (K, 3) BGR 0..255.
        layers: (K,) drawing order (wall panels 0, their seams 1, light poles 2, which stand
            between the camera's side of the road and the wall); far to near within one.
    """

    quads: np.ndarray
    colours: np.ndarray
    layers: np.ndarray


def vertical_quads(a: np.ndarray, b: np.ndarray, height: float) -> np.ndarray:
    """Quads (K, 4, 3) over the ground segments a[k] -> b[k] (K, 2), ``height`` ft tall."""
    z0, z1 = np.zeros((len(a), 1)), np.full((len(a), 1), height)
    return np.stack([np.hstack([a, z0]), np.hstack([b, z0]), np.hstack([b, z1]),
                     np.hstack([a, z1])], axis=1)


def make_roadside(site: Site, cam: SimCamera, seed: int) -> Roadside:
    """The sound wall and light poles around one camera's view."""
    rng = np.random.default_rng([seed, 11, cam.pole])
    xs = [e[k] for e in cam.extent.values() for k in (0, 1)]
    x_lo, x_hi = min(xs) - _MARGIN_FT, max(xs) + _MARGIN_FT
    edge = 12.0 + site.lanes * site.lane_width
    # sound wall: panels along y = edge + offset on the EB side
    px = np.arange(np.floor(x_lo / PANEL_FT) * PANEL_FT, x_hi, PANEL_FT)
    wall_y = edge + WALL_OFFSET_FT   # roadway y is positive on the EB side
    a, _ = site.roadway.roadway_to_state(px, np.full(len(px), wall_y))
    b, _ = site.roadway.roadway_to_state(px + PANEL_FT, np.full(len(px), wall_y))
    quads = [vertical_quads(a, b, WALL_HEIGHT_FT)]
    grey = rng.uniform(120, 200, len(px))
    colours = [np.column_stack([grey, grey * 0.97, grey * 0.93])]
    quads.append(vertical_quads(a, a + (b - a) * 0.06, WALL_HEIGHT_FT))    # dark joints
    colours.append(np.full((len(px), 3), 60.0))
    layers = [np.zeros(len(px), int), np.ones(len(px), int)]
    # light poles: in the median and beyond the EB shoulder, two faces each
    lx = np.arange(np.ceil(x_lo / LIGHT_POLE_EVERY_FT) * LIGHT_POLE_EVERY_FT, x_hi,
                   LIGHT_POLE_EVERY_FT)
    for y in (0.0, edge + 6.0):
        half = LIGHT_POLE_WIDTH_FT / 2
        for dx, dy in ((half, 0.0), (0.0, half)):
            a, _ = site.roadway.roadway_to_state(lx - dx, np.full(len(lx), y - dy))
            b, _ = site.roadway.roadway_to_state(lx + dx, np.full(len(lx), y + dy))
            quads.append(vertical_quads(a, b, LIGHT_POLE_FT))
            colours.append(np.full((len(lx), 3), 150.0 + 40.0 * (dy > 0)))
            layers.append(np.full(len(lx), 2))
    return Roadside(np.concatenate(quads), np.concatenate(colours), np.concatenate(layers))


def sun_direction(cfg: RenderConfig, t: float) -> np.ndarray:
    """(3,) unit vector from the ground towards the sun at ``t`` s (state plane axes)."""
    az = np.radians(cfg.sun_azimuth_deg + cfg.sun_deg_per_hour * t / 3600.0)
    el = np.radians(cfg.sun_elevation_deg)
    return np.array([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)])


def shadow_quads(quads: np.ndarray, sun: np.ndarray) -> np.ndarray:
    """(K, 4, 3) ground quads (z = 0) of the shadows of vertical quads (K, 4, 3) standing on
    the ground: each top corner moved down the sun's ray ``sun`` (3,) to the ground."""
    tops = quads[:, 2:]
    reach = tops[..., 2:3] / sun[2] * sun[None, None, :2]
    ground = np.concatenate([tops[..., :2] - reach, np.zeros(tops.shape[:2] + (1,))], axis=2)
    return np.concatenate([quads[:, :2], ground], axis=1)


def project_quads(camera: PinholeCamera, pts: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project (K, 4, 3) points: (K, 4, 2) int32 px with 2 fractional bits, (K,) whether
    every corner is in front of the camera, and (K,) the corners' mean depth (ft)."""
    pix, depth = camera.project(pts.reshape(-1, 3))
    depth = depth.reshape(-1, 4)
    pix = np.nan_to_num(pix.reshape(-1, 4, 2), nan=-1e5).clip(-1e5, 1e5)
    return (np.round(pix * 4).astype(np.int32), np.asarray((depth > 1.0).all(axis=1)),
            depth.mean(axis=1))


def draw_roadside(frame: np.ndarray, roadside: Roadside, camera: PinholeCamera,
                  cfg: RenderConfig, t: float) -> np.ndarray:
    """``frame`` with the shadows (darkened ground) and the structures (far first) drawn
    in; a new array."""
    out = frame.copy()
    q = roadside.quads
    polys, front, _ = project_quads(camera, shadow_quads(q, sun_direction(cfg, t)))
    mask = np.zeros(out.shape[:2], np.uint8)
    for poly in polys[front]:
        cv2.fillConvexPoly(mask, cv2.convexHull(poly), 255, cv2.LINE_AA, 2)
    gain = 1.0 - (1.0 - SHADOW_GAIN) * mask[..., None] / 255.0
    out = (out * gain).astype(np.uint8)
    polys, front, depth = project_quads(camera, q)
    for k in np.lexsort((-depth, roadside.layers)):
        if front[k]:
            cv2.fillConvexPoly(out, polys[k], roadside.colours[k].tolist(), cv2.LINE_AA, 2)
    return out

"""Camera frames: the road surface with its markings warped into the image with the true
P(t), vehicles drawn on top as shaded 3D prisms far to near (correct occlusion), then noise,
optional blur, JPEG.

Each camera gets a top-down texture of its part of the road (0.5 ft per texel) made once:
asphalt with grain, solid white edge lines and yellow lines, 10-ft lane dashes every 40 ft,
and roadside texture that SIFT can match.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from i24_calib.pinhole import PinholeCamera
from i24_redact.plates import PlateRegions
from i24_sim.geometry import SimCamera, Site
from i24_sim.plates import draw_plates
from i24_sim.private import PrivateScene, draw_private
from i24_sim.roadside import Roadside, draw_roadside
from i24_sim.scenario import RenderConfig

__all__ = ["CLASS_COLOURS", "GroundTexture", "make_texture", "render_frame"]

FT_PER_TEXEL = 0.5
_COARSE = 8
_MARGIN_FT = 250.0
_LINE_FT = 0.5
_DASH_FT, _DASH_PERIOD_FT = 10.0, 40.0
CLASS_COLOURS = np.array([  # BGR per class id
    (170, 60, 40), (60, 60, 170), (190, 190, 190), (40, 120, 40), (230, 230, 235),
    (40, 140, 200), (30, 30, 30), (110, 110, 160)], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class GroundTexture:
    """A top-down image of the road: texel (i, j) is state plane ``origin + (j, -i) * res``.

    Attributes:
        image: (H, W, 3) uint8 BGR.  to_state: (3, 3) texel (col, row, 1) -> state plane ft.
    """

    image: np.ndarray
    to_state: np.ndarray


def make_texture(site: Site, cam: SimCamera, seed: int) -> GroundTexture:
    """The road texture around one camera's view."""
    xs = [e[k] for e in cam.extent.values() for k in (0, 1)]
    x_lo, x_hi = min(xs) - _MARGIN_FT, max(xs) + _MARGIN_FT
    half = 12.0 + site.lanes * site.lane_width + 60.0
    gx, gy = np.meshgrid(np.linspace(x_lo, x_hi, 40), np.linspace(-half, half, 9))
    corners, _ = site.roadway.roadway_to_state(gx.ravel(), gy.ravel())
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    w, h = (np.ceil((hi - lo) / FT_PER_TEXEL)).astype(int) + 1
    to_state = np.array([[FT_PER_TEXEL, 0, lo[0]], [0, -FT_PER_TEXEL, hi[1]], [0, 0, 1.0]])
    # Roadway coordinates are smooth in the state plane: compute them every _COARSE texels
    # and interpolate bilinearly (errors far below a texel).
    cw, ch = -(-w // _COARSE) + 1, -(-h // _COARSE) + 1
    cols, rows = np.meshgrid(np.arange(cw) * _COARSE, np.arange(ch) * _COARSE)
    state = np.stack([lo[0] + cols * FT_PER_TEXEL, hi[1] - rows * FT_PER_TEXEL], -1)
    rp = site.roadway.state_to_roadway(state.reshape(-1, 2))
    map_x, map_y = np.meshgrid(np.arange(w, dtype=np.float32) / _COARSE,
                               np.arange(h, dtype=np.float32) / _COARSE)
    rx, ry = (cv2.remap(a.reshape(ch, cw), map_x, map_y, cv2.INTER_LINEAR)
              for a in (np.nan_to_num(rp.x, nan=-1e4), np.nan_to_num(rp.y, nan=1e4)))
    ry = np.abs(ry)
    rng = np.random.default_rng([seed, 3])
    image = _surface(rx, ry, site, rng)
    return GroundTexture(image, to_state)


def _surface(rx: np.ndarray, ry: np.ndarray, site: Site, rng: np.random.Generator) -> np.ndarray:
    h, w = rx.shape
    edge = 12.0 + site.lanes * site.lane_width
    grain = rng.normal(0, 6, (h, w))
    grass = cv2.GaussianBlur(rng.normal(0, 40, (h, w)), (0, 0), 3) + rng.normal(0, 10, (h, w))
    img = np.empty((h, w, 3))
    road = (ry <= edge + 2.0) & (ry >= 10.0)
    img[...] = np.stack([60 + grass * 0.6, 105 + grass, 70 + grass * 0.8], -1)  # roadside
    img[road] = (95 + grain[road])[:, None]
    median = ry < 10.0
    img[median] = np.stack([85 + grass[median], 95 + grass[median], 95 + grass[median]], -1)
    line = lambda y0: np.abs(ry - y0) <= _LINE_FT / 2  # noqa: E731
    img[line(12.0)] = (40, 200, 230)          # yellow lines (BGR)
    img[line(edge)] = (235, 235, 235)          # edge lines
    dash = np.mod(rx, _DASH_PERIOD_FT) < _DASH_FT
    for k in range(1, site.lanes):
        img[line(12.0 + k * site.lane_width) & dash] = (235, 235, 235)
    return np.clip(img, 0, 255).astype(np.uint8)


def render_frame(texture: GroundTexture, camera: PinholeCamera, corners: np.ndarray,
                 classes: np.ndarray, cfg: RenderConfig, rng: np.random.Generator,
                 t: float = 0.0, phase: float = 0.0, roadside: Roadside | None = None,
                 plates: tuple[PlateRegions, np.ndarray] | None = None,
                 private: PrivateScene | None = None) -> np.ndarray:
    """One BGR frame (H, W, 3) uint8: ground through P's road-plane homography, the
    ``roadside`` structures and their shadows at time ``t`` s, then the boxes (M, 8, 2) px
    (far first) as prisms: a shaded silhouette with a lit top face, and the box's
    ``plates`` (regions, (M,) texts per box) on its visible end faces (the ``private``
    house and walkers drawn before the boxes); then the
    illumination gain (``phase`` rad per camera), noise and blur."""
    to_image = camera.p[:, [0, 1, 3]] @ texture.to_state
    frame = cv2.warpPerspective(texture.image, to_image, (camera.width, camera.height),
                                flags=cv2.INTER_LINEAR, borderValue=(120, 140, 150))
    if roadside is not None:
        frame = draw_roadside(frame, roadside, camera, cfg, t)
    if private is not None:
        draw_private(frame, private, camera, t)
    pts = np.round(corners * 4).astype(np.int32)  # 2 fractional bits
    for k, (box, cls) in enumerate(zip(pts, classes, strict=True)):  # far to near: painter's
        colour = CLASS_COLOURS[int(cls) % len(CLASS_COLOURS)]
        cv2.fillConvexPoly(frame, cv2.convexHull(box), (colour * 0.6).tolist(), cv2.LINE_AA, 2)
        cv2.fillConvexPoly(frame, box[[4, 5, 7, 6]], np.minimum(colour * 1.1, 255).tolist(),
                           cv2.LINE_AA, 2)
        if plates is not None:
            mine = plates[0].box == k
            draw_plates(frame, plates[0].quads[mine], [plates[1][k]] * int(mine.sum()))
    if cfg.illumination > 0:  # clouds and sun: a slow gain change, out of phase per camera
        gain = 1.0 + cfg.illumination * np.sin(2 * np.pi * t / cfg.illumination_period_s
                                               + phase)
        frame = cv2.convertScaleAbs(frame, alpha=gain)
    if cfg.noise_sigma > 0:
        frame = cv2.add(frame, _noise(frame.shape, cfg.noise_sigma, rng), dtype=cv2.CV_8U)
    if cfg.blur:
        frame = cv2.GaussianBlur(frame, (3, 3), 0)
    return frame


def _noise(shape: tuple[int, ...], sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Zero-mean sensor noise as int16 (cheap: uniform with the given standard deviation)."""
    half = sigma * np.sqrt(3.0)
    return rng.integers(-int(half), int(half) + 1, shape, dtype=np.int16)

"""What redaction must hide beside the road, for one camera: a house and people walking.

The seed (App. 7-8) masks a private residence in every camera that sees it and blurs the
regions with visible people.  With ``render.house_camera`` set, that camera's frames show

* a house: a 40 x 30 ft box with a 20 ft roof line, ``HOUSE_OFFSET_FT`` beyond an edge line,
  where the camera sees it best;
* ``render.pedestrians`` people (1.5 ft wide, 5.8 ft tall: two crossed upright quads) walking
  along that shoulder at ``WALK_FT_S`` near the house, each for a span of the scenario.

The scenario's truth of them is a redactions file (``redactions.json`` beside the bag,
:mod:`i24_redact.polygons`): the house's image hull (over every frame, grown by
``TRUTH_MARGIN_PX``) as a virtual mask, and each person's swept hull as a ``blur`` polygon
from the first to the last frame it is seen in.  Units: state plane ft, z up; px.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from i24_calib.pinhole import PinholeCamera
from i24_redact.plates import grow_quads
from i24_redact.polygons import CameraRedactions, TimedPolygon
from i24_sim.geometry import SimCamera, Site
from i24_sim.roadside import project_quads, vertical_quads

__all__ = ["HOUSE_OFFSET_FT", "TRUTH_MARGIN_PX", "WALK_FT_S", "PrivateScene", "PrivateTruth",
           "draw_private", "make_private_scene"]

HOUSE_OFFSET_FT = 30.0
HOUSE_SIZE_FT = (40.0, 30.0, 20.0)       # along the road, across, height
PERSON_FT = (1.5, 5.8)                   # width, height
WALK_FT_S = 4.5
SHOULDER_FT = 6.0                        # people walk this far beyond the EB edge line
TRUTH_MARGIN_PX = 6.0
_HOUSE_COLOURS = np.array([(90, 110, 170), (80, 100, 150), (100, 120, 180), (85, 105, 160),
                           (60, 60, 70)], float)        # four walls (BGR brick), the roof


@dataclass(frozen=True, eq=False)
class PrivateScene:
    """The house's quads (5, 4, 3) ft and each person's walk: ``start_x`` (P,) roadway ft,
    ``y`` roadway ft, ``spans`` (P, 2) s (appears, leaves)."""

    camera_id: str
    house: np.ndarray
    start_x: np.ndarray
    y: float
    spans: np.ndarray
    site: Site


def _house_place(site: Site, cam: SimCamera) -> tuple[float, float]:
    """(x, side): the roadway x of the house's middle and the side (+1 EB, -1 WB) where its
    footprint's centre lies deepest inside the camera's image at rest."""
    edge = 12.0 + site.lanes * site.lane_width
    lo = min(e[0] for e in cam.extent.values()) - 200.0
    hi = max(e[1] for e in cam.extent.values()) + 200.0
    xs = np.tile(np.linspace(lo, hi, 61), 2)
    side = np.repeat([1.0, -1.0], 61)
    y = side * (edge + HOUSE_OFFSET_FT + HOUSE_SIZE_FT[1] / 2)
    centre, _ = site.roadway.roadway_to_state(xs, y)
    pix, depth = cam.camera.project(np.column_stack([centre, np.zeros(len(xs))]))
    w, h = cam.camera.width, cam.camera.height
    margin = np.minimum.reduce([pix[:, 0], w - pix[:, 0], pix[:, 1], h - pix[:, 1]])
    margin = np.where((depth > 1.0) & np.isfinite(margin), margin, -np.inf)
    best = int(np.argmax(margin))
    return float(xs[best]), float(side[best])


def make_private_scene(site: Site, cam: SimCamera, pedestrians: int, duration_s: float,
                       seed: int) -> PrivateScene:
    """The house (where the camera sees it best) and the walkers of camera ``cam``."""
    edge = 12.0 + site.lanes * site.lane_width
    x_mid, side = _house_place(site, cam)
    length, depth, height = HOUSE_SIZE_FT
    x0, y0 = x_mid - length / 2, side * (edge + HOUSE_OFFSET_FT)
    xs = np.array([x0, x0 + length, x0 + length, x0])
    ys = y0 + side * np.array([0.0, 0.0, depth, depth])
    foot, _ = site.roadway.roadway_to_state(xs, ys)
    walls = vertical_quads(foot, np.roll(foot, -1, axis=0), height)          # (4, 4, 3)
    roof = np.hstack([foot, np.full((4, 1), height)])[None]                  # (1, 4, 3)
    rng = np.random.default_rng([seed, 41])
    start = x_mid + rng.uniform(-150.0, 50.0, pedestrians)
    t0 = rng.uniform(0.0, 0.4 * duration_s, pedestrians)
    spans = np.column_stack([t0, np.minimum(t0 + rng.uniform(0.3, 0.6) * duration_s,
                                            duration_s)])
    return PrivateScene(cam.camera_id, np.concatenate([walls, roof]), start,
                        side * (edge + SHOULDER_FT), spans, site)


def _people(scene: PrivateScene, t: float, which: np.ndarray | None = None) -> np.ndarray:
    """(2 Q, 4, 3) ft: two crossed quads per person walking at time ``t`` s (of ``which``
    people only, where given)."""
    walking = (scene.spans[:, 0] <= t) & (t <= scene.spans[:, 1])
    if which is not None:
        walking &= which
    x = scene.start_x[walking] + WALK_FT_S * (t - scene.spans[walking, 0])
    half, height = PERSON_FT[0] / 2, PERSON_FT[1]
    quads = []
    for dx, dy in ((half, 0.0), (0.0, half)):
        a, _ = scene.site.roadway.roadway_to_state(x - dx, np.full(len(x), scene.y - dy))
        b, _ = scene.site.roadway.roadway_to_state(x + dx, np.full(len(x), scene.y + dy))
        quads.append(vertical_quads(a, b, height))
    return np.concatenate(quads) if len(x) else np.zeros((0, 4, 3))


def draw_private(frame: np.ndarray, scene: PrivateScene, camera: PinholeCamera,
                 t: float) -> None:
    """Draw the house (far faces first) and the people walking at ``t`` into ``frame``."""
    polys, front, depth = project_quads(camera, scene.house)
    for k in np.argsort(-depth):
        if front[k]:
            cv2.fillConvexPoly(frame, polys[k], _HOUSE_COLOURS[k].tolist(), cv2.LINE_AA, 2)
    polys, front, _ = project_quads(camera, _people(scene, t))
    for k, poly in enumerate(polys):
        if front[k]:
            colour = (40, 40, 150) if k % 2 else (150, 90, 40)    # shirt colours
            cv2.fillConvexPoly(frame, poly, colour, cv2.LINE_AA, 2)


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of image points (N, 2) px, every edge moved ``TRUTH_MARGIN_PX`` out."""
    pts = np.clip(points, -1e5, 1e5).astype(np.float32)
    hull = cv2.convexHull(pts).reshape(-1, 2).astype(np.float64)
    return grow_quads(hull[None], TRUTH_MARGIN_PX)[0]


class PrivateTruth:
    """Gathers the image points of the house and of each person, frame by frame."""

    def __init__(self, scene: PrivateScene) -> None:
        self.scene = scene
        self._house: list[np.ndarray] = []
        self._people: dict[int, tuple[list[np.ndarray], list[float]]] = {}

    def add(self, camera: PinholeCamera, t: float) -> None:
        """What the frame at ``t`` s shows through ``camera`` (its true P at that time)."""
        pix, depth = camera.project(self.scene.house.reshape(-1, 3))
        self._house.append(pix[depth > 1.0])
        for p in range(len(self.scene.start_x)):
            quads = _people(self.scene, t, np.arange(len(self.scene.start_x)) == p)
            if len(quads):
                pix, depth = camera.project(quads.reshape(-1, 3))
                seen = self._people.setdefault(p, ([], []))
                seen[0].append(pix[depth > 1.0])
                seen[1].append(t)

    def redactions(self, time_origin_ns: int) -> CameraRedactions:
        """The truth as the camera's redactions (times in s from ``time_origin_ns``)."""
        masks = (_hull(np.concatenate(self._house)),) if self._house else ()
        polys = tuple(TimedPolygon(_hull(np.concatenate(pts)), min(times), max(times), "blur")
                      for pts, times in self._people.values())
        return CameraRedactions(masks, polys, None, time_origin_ns)

"""Licence-plate regions from 3D boxes in pixels: the plate on each visible end face.

A vehicle's rear face (``bbl, bbr, btr, btl``) and front face (``fbr, fbl, ftl, ftr``) are
planar quads, so the image of the face is a homography of the unit square (``u`` across the
face from the viewer's left, ``v`` up from the ground; Heckbert's square-to-quad map).  The
plate sits at the class's plate position on it (:data:`PLATE_SPECS`, ft, as fractions of the
class's mean width and height), grown by a margin in feet (where plates sit varies between
vehicles) and in pixels (corner noise).  A face is seen from outside when its corners, in
the order above, run counter-clockwise on the screen (negative shoelace area with y down);
the plates of faces turned away are not returned.

Corner order of the boxes: ``fbr, fbl, bbr, bbl, ftr, ftl, btr, btl`` (i24_calib.boxes).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.classes import MEAN_SIZE_FT, NUM_CLASSES, VehicleClass
from i24_msgs_py.errors import ConfigError, FieldError
from i24_msgs_py.settings import check_settings, setting

__all__ = ["FACES", "PLATE_SPECS", "PlateConfig", "PlateRegions", "PlateSpec", "face_quads",
           "facing_camera", "grow_quads", "plate_regions", "signed_areas", "square_to_quad"]

#: the end faces' corner indices, viewer-left-bottom first, counter-clockwise seen from outside
FACES = {"rear": (3, 2, 6, 7), "front": (0, 1, 5, 4)}


@dataclass(frozen=True)
class PlateSpec:
    """Where a class carries its plate on an end face (ft): centre height above the ground,
    plate width and height (US plates are 1 x 0.5 ft; motorcycles' 0.58 x 0.33)."""

    centre_height_ft: float
    width_ft: float = 1.0
    height_ft: float = 0.5


PLATE_SPECS: dict[VehicleClass, PlateSpec] = {
    VehicleClass.SEDAN: PlateSpec(2.0),
    VehicleClass.MIDSIZE: PlateSpec(2.2),
    VehicleClass.VAN: PlateSpec(2.5),
    VehicleClass.PICKUP: PlateSpec(2.6),
    VehicleClass.SEMI: PlateSpec(3.0),
    VehicleClass.TRUCK: PlateSpec(3.0),
    VehicleClass.MOTORCYCLE: PlateSpec(1.0, 0.58, 0.33),
    VehicleClass.TRAILER: PlateSpec(2.5),
}


@dataclass(frozen=True)
class PlateConfig:
    """How much to cover around the nominal plate."""

    #: grown on each side in ft: plates sit +-0.25 ft from the class's position, and the
    #: face's size in ft is the class's mean.  Measured on scenarios/privacy.yaml's
    #: detections: margins (0.4 ft, 2 px) cover 94.8 % of the legible plates, (0.6, 3)
    #: 95.9 %, (1.0, 4) 96.2 %
    margin_ft: float = setting(0.6, ge=0.0, le=5.0)
    #: then every edge moved out this far (px): the boxes' corner error
    margin_px: float = setting(3.0, ge=0.0, le=50.0)
    #: faces with a shoelace area below this (px^2, > 0: slightly turned away) count as seen
    edge_on_px2: float = setting(2.0, ge=0.0)

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True, eq=False)
class PlateRegions:
    """The plates to cover in one frame.

    Attributes:
        quads: (K, 4, 2) float px, counter-clockwise on the screen.
        box: (K,) int index of the box each plate belongs to.
        face: (K,) int 0 rear, 1 front.
    """

    quads: np.ndarray
    box: np.ndarray
    face: np.ndarray

    def __post_init__(self) -> None:
        k = len(self.quads)
        if self.quads.shape != (k, 4, 2) or self.box.shape != (k,) or self.face.shape != (k,):
            raise FieldError("PlateRegions", f"expected quads (K, 4, 2), box (K,), face (K,); "
                             f"got {self.quads.shape}, {self.box.shape}, {self.face.shape}")


def face_quads(corners: np.ndarray) -> np.ndarray:
    """(M, 2, 4, 2) px: the rear and the front face of each box (M, 8, 2) px."""
    return corners[:, np.array([FACES["rear"], FACES["front"]])]


def signed_areas(quads: np.ndarray) -> np.ndarray:
    """(...,) px^2 shoelace areas of polygons (..., N, 2) px; negative: counter-clockwise on
    the screen (y down)."""
    x, y = quads[..., 0], quads[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, -1) - np.roll(x, -1, -1) * y, axis=-1)


def facing_camera(quads: np.ndarray, edge_on_px2: float = 0.0) -> np.ndarray:
    """(...,) bool: the faces (..., 4, 2) px whose outside the camera sees."""
    return signed_areas(quads) < edge_on_px2


def square_to_quad(quads: np.ndarray) -> np.ndarray:
    """(K, 3, 3) homographies taking the unit square's (0,0), (1,0), (1,1), (0,1) to each
    quad's four corners (K, 4, 2) (Heckbert 1989, the square-to-quad case)."""
    x, y = quads[..., 0], quads[..., 1]
    dx1, dx2, dx3 = x[:, 1] - x[:, 2], x[:, 3] - x[:, 2], x[:, 0] - x[:, 1] + x[:, 2] - x[:, 3]
    dy1, dy2, dy3 = y[:, 1] - y[:, 2], y[:, 3] - y[:, 2], y[:, 0] - y[:, 1] + y[:, 2] - y[:, 3]
    den = dx1 * dy2 - dx2 * dy1
    den = np.where(np.abs(den) < 1e-12, 1e-12, den)   # a degenerate face: any finite map
    g, h = (dx3 * dy2 - dx2 * dy3) / den, (dx1 * dy3 - dx3 * dy1) / den
    out = np.empty((len(quads), 3, 3))
    out[:, 0] = np.stack([x[:, 1] - x[:, 0] + g * x[:, 1], x[:, 3] - x[:, 0] + h * x[:, 3],
                          x[:, 0]], -1)
    out[:, 1] = np.stack([y[:, 1] - y[:, 0] + g * y[:, 1], y[:, 3] - y[:, 0] + h * y[:, 3],
                          y[:, 0]], -1)
    out[:, 2] = np.stack([g, h, np.ones_like(g)], -1)
    return out


def _class_table(class_sizes: Mapping[VehicleClass, tuple[float, float, float]] | None
                 ) -> np.ndarray:
    """(NUM_CLASSES, 5) ft per class: the plate's half-width, its bottom and top heights,
    and the face's width and height (the class size)."""
    sizes = {**MEAN_SIZE_FT, **(class_sizes or {})}
    table = np.empty((NUM_CLASSES, 5))
    for cls in VehicleClass:
        spec, (_, w, h) = PLATE_SPECS[cls], sizes[cls]
        table[cls] = (spec.width_ft / 2, spec.centre_height_ft - spec.height_ft / 2,
                      spec.centre_height_ft + spec.height_ft / 2, w, h)
    return table


def plate_regions(corners: np.ndarray, classes: np.ndarray, config: PlateConfig = PlateConfig(),
                  class_sizes: Mapping[VehicleClass, tuple[float, float, float]] | None = None,
                  offsets_ft: np.ndarray | None = None) -> PlateRegions:
    """The plate quads to cover for boxes ``corners`` (M, 8, 2) px of ``classes`` (M,).

    Class sizes (l, w, h ft; default the seed's means) turn the plate's feet into fractions
    of the face.  Every visible end face gets one quad: its plate grown by ``margin_ft``,
    clipped to the face, mapped through the face's homography, grown by ``margin_px``.
    ``offsets_ft`` (M, 2): where each vehicle's plates sit off its class's position (across,
    up; ft), where that is known (the simulator's truth); default 0.
    """
    corners = np.asarray(corners, np.float64)
    classes = np.asarray(classes, np.int64)
    if corners.ndim != 3 or corners.shape[1:] != (8, 2) or classes.shape != corners.shape[:1]:
        raise FieldError("corners", f"expected (M, 8, 2) px and (M,) classes, got "
                         f"{corners.shape} and {classes.shape}")
    if len(classes) and (classes.min() < 0 or classes.max() >= NUM_CLASSES):
        raise ConfigError(f"class ids must be 0..{NUM_CLASSES - 1}", key="classes")
    faces = face_quads(corners)                                   # (M, 2, 4, 2)
    box, face = np.nonzero(facing_camera(faces, config.edge_on_px2))
    quads = faces[box, face]
    half_u, v_lo, v_hi, w_ft, h_ft = _class_table(class_sizes)[classes[box]].T
    du, dv = (np.zeros((2, len(box))) if offsets_ft is None
              else np.asarray(offsets_ft, np.float64)[box].T)
    m = config.margin_ft
    u0, u1 = 0.5 + (du - half_u - m) / w_ft, 0.5 + (du + half_u + m) / w_ft
    v0 = np.maximum(v_lo + dv - m, 0.0) / h_ft
    v1 = np.minimum(v_hi + dv + m, h_ft) / h_ft
    uv = np.stack([np.stack([u0, v0], -1), np.stack([u1, v0], -1), np.stack([u1, v1], -1),
                   np.stack([u0, v1], -1)], 1).clip(0.0, 1.0)     # (K, 4, 2)
    hom = square_to_quad(quads)
    pts = np.einsum("kij,knj->kni", hom, np.concatenate([uv, np.ones_like(uv[..., :1])], -1))
    px = grow_quads(pts[..., :2] / pts[..., 2:3], config.margin_px)
    return PlateRegions(px, box, face)


def grow_quads(quads: np.ndarray, margin_px: float) -> np.ndarray:
    """Convex polygons (K, N, 2) px (quads: N = 4) with every edge moved ``margin_px``
    outwards (mitred corners: each corner moves by d with d . n = margin for both its
    edges' normals n)."""
    if margin_px == 0 or len(quads) == 0:
        return quads
    edge = np.roll(quads, -1, axis=1) - quads                       # corner i -> i + 1
    normal = np.stack([edge[..., 1], -edge[..., 0]], -1)
    normal /= np.maximum(np.linalg.norm(normal, axis=-1, keepdims=True), 1e-12)
    mid = quads + 0.5 * edge
    outwards = np.sum((mid - quads.mean(axis=1, keepdims=True)) * normal, -1) >= 0
    normal = np.where(outwards[..., None], normal, -normal)
    before = np.roll(normal, 1, axis=1)                             # edge i - 1 -> i
    cos = np.sum(before * normal, -1, keepdims=True)
    return quads + margin_px * (before + normal) / np.maximum(1.0 + cos, 1e-3)

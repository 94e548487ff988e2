"""3D vehicle boxes between image, state plane and roadway coordinates (seed, App. 1.2-1.4).

Corner order everywhere: ``fbr, fbl, bbr, bbl, ftr, ftl, btr, btl`` (i24_msgs_py.arrays);
left/right are as seen by the driver, so "left" faces the median in both directions.

* image -> state plane (App. 1.2, steps i-v): the four bottom corners go to the road plane
  through H; the height is the h minimizing the image distance between the top corners and
  P applied to the footprint raised by h (algebraic least squares start, Gauss-Newton steps).
  A fitted height <= 0 (top corners below the footprint: a bad top, not a bad box) falls
  back to the box's class height where one is given, and is counted (``height_from_class``).
* state plane <-> roadway (eq. 7-13): the back- and front-bottom-centres go to roadway
  coordinates; x is the back-bottom-centre's, y the mean of both centres', l the arc length
  of the median between their feet, S(x_f) - S(x_b) (not x_f - x_b: the spline parameter is
  not arc length everywhere), w the mean left-right corner separation along the local
  normal.  The inverse builds the 8 corners of the roadway rectangle (exact on curves: each
  corner separately; the front at the x whose arc length is S(x) + l, eq. 13).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i24_calib.homography import project_to_image
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid

__all__ = [
    "BOTTOM",
    "TOP",
    "RoadwayBoxSet",
    "StateBoxes",
    "image_to_roadway_boxes",
    "image_to_state_boxes",
    "roadway_to_state_corners",
    "state_corners_to_image",
    "state_to_roadway_boxes",
]

BOTTOM = np.array([0, 1, 2, 3])  # fbr fbl bbr bbl
TOP = np.array([4, 5, 6, 7])     # ftr ftl btr btl (each above the matching bottom corner)
_BOTTOM, _TOP = slice(0, 4), slice(4, 8)   # the same, as views
_GAUSS_NEWTON_STEPS = 2
_MIN_FOOTPRINT_FT2 = 1.0
_UNSET = np.zeros(0, bool)   # height_from_class not given: none of the boxes


@dataclass(frozen=True)
class StateBoxes:
    """Boxes on the road plane.

    Attributes:
        footprint: (N, 4, 2) state plane ft, corners fbr, fbl, bbr, bbl.
        height: (N,) ft.
        reason: (N,) uint8 validity codes.
        height_from_class: (N,) bool, the fitted height was <= 0 and the class height used.
    """

    footprint: np.ndarray
    height: np.ndarray
    reason: np.ndarray
    height_from_class: np.ndarray = field(default_factory=lambda: _UNSET)

    def __post_init__(self) -> None:
        if self.height_from_class is _UNSET:
            object.__setattr__(self, "height_from_class", np.zeros(len(self.height), bool))


@dataclass(frozen=True)
class RoadwayBoxSet:
    """Boxes in roadway coordinates, back-bottom-centre reference, all ft.

    Attributes:
        x, y, length, width, height: (N,) float64 (length: arc length along the median).
        direction: (N,) int8, +1 EB, -1 WB.
        reason: (N,) uint8 validity codes.
        height_from_class: (N,) bool, valid boxes whose height is their class height (the
            fitted one was <= 0); ``height_from_class.sum()`` counts them.
    """

    x: np.ndarray
    y: np.ndarray
    length: np.ndarray
    width: np.ndarray
    height: np.ndarray
    direction: np.ndarray
    reason: np.ndarray
    height_from_class: np.ndarray = field(default_factory=lambda: _UNSET)

    def __post_init__(self) -> None:
        if self.height_from_class is _UNSET:
            object.__setattr__(self, "height_from_class", np.zeros(len(self.x), bool))


def _fit_height(p: np.ndarray, x: np.ndarray, y: np.ndarray, ox: np.ndarray, oy: np.ndarray,
                ground_w: np.ndarray) -> np.ndarray:
    """Height (N,) whose raised footprint (x, y: (4, N) ft) best reprojects onto the top
    corners (ox, oy: (4, N) px); ``ground_w`` (4, N) is the footprint's third image row.

    The raised corner's image residual is (e + h f) / w with w = g_w + h u_w, its
    derivative in h k / w^2 with k = u g_w - g u_w, independent of h; so each Gauss-Newton
    step needs only w and the per-corner sums e.k, f.k and |k|^2 (k = f g_w - u_w e).
    """
    g_x, g_y = p[0, 0] * x + p[0, 1] * y + p[0, 3], p[1, 0] * x + p[1, 1] * y + p[1, 3]
    u_x, u_y, u_w = p[0, 2], p[1, 2], p[2, 2]
    # Algebraic: (g_x + h u_x) - o_x (g_w + h u_w) = 0 for x and y, least squares in h.
    ex, ey = g_x - ox * ground_w, g_y - oy * ground_w
    fx, fy = u_x - ox * u_w, u_y - oy * u_w
    ef, ff = ex * fx + ey * fy, fx * fx + fy * fy
    h = -ef.sum(axis=0) / ff.sum(axis=0)
    ek = ground_w * ef - u_w * (ex * ex + ey * ey)      # e . k
    fk = ground_w * ff - u_w * ef                       # f . k
    kk = ground_w * fk - u_w * ek                       # |k|^2
    for _ in range(_GAUSS_NEWTON_STEPS):  # geometric error
        r = 1.0 / (ground_w + h * u_w)
        r2 = r * r
        h = h - ((ek + h * fk) * (r2 * r)).sum(axis=0) / (kk * (r2 * r2)).sum(axis=0)
    return h


def _polygon_area(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Area (N,) of the quadrilaterals fbr, fbl, bbl, bbr (x, y: (4, N) ft; ft^2), by the
    shoelace formula."""
    # ring order 0 -> 1 -> 3 -> 2: diagonals (0, 3) and (1, 2)
    return 0.5 * np.abs((x[0] - x[3]) * (y[1] - y[2]) - (x[1] - x[2]) * (y[0] - y[3]))


@dataclass(frozen=True)
class _Plane:
    """Boxes on the road plane as columns: footprint corners x, y (4, N) ft (fbr, fbl, bbr,
    bbl; NaN for bad boxes), height (N,) ft, reason (N,) and height_from_class (N,)."""

    x: np.ndarray
    y: np.ndarray
    height: np.ndarray
    reason: np.ndarray
    height_from_class: np.ndarray

    def state_boxes(self) -> StateBoxes:
        return StateBoxes(np.stack([self.x.T, self.y.T], axis=-1), self.height, self.reason,
                          self.height_from_class)


def _det_sign(p: np.ndarray) -> np.ndarray | float:
    """sign(det(P[:, :3])) of one P (3, 4), or (N,) of one P per box (3, 4, N)."""
    if p.ndim == 2:
        return float(np.sign(np.linalg.det(p[:, :3])))
    return np.sign(np.linalg.det(np.moveaxis(p[:, :3], -1, 0)))


def _image_to_plane(corners: np.ndarray, h: np.ndarray, p: np.ndarray,
                    class_height: np.ndarray | None) -> _Plane:
    """:func:`image_to_state_boxes` on columns (each op on contiguous (4, N) rows).  ``h``
    (3, 3) and ``p`` (3, 4) serve every box, or (3, 3, N) and (3, 4, N) one per box (boxes
    of many camera-sides in one pass): every entry broadcasts against the (4, N) rows."""
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 8, 2)
    cols = np.ascontiguousarray(c.reshape(-1, 16).T)       # (16, N): x0 y0 x1 y1 ...
    finite = np.isfinite(cols).all(axis=0)
    if not finite.all():
        cols = np.where(finite, cols, 0.0)
    u, v = cols[0::2], cols[1::2]                           # (8, N) views
    ub, vb = u[_BOTTOM], v[_BOTTOM]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = h[2, 0] * ub + h[2, 1] * vb + h[2, 2]
        x = (h[0, 0] * ub + h[0, 1] * vb + h[0, 2]) / w
        y = (h[1, 0] * ub + h[1, 1] * vb + h[1, 2]) / w
        depth = p[2, 0] * x + p[2, 1] * y + p[2, 3]        # third image row of the footprint
        height = _fit_height(p, x, y, u[_TOP], v[_TOP], depth)
    from_class = np.zeros(len(height), dtype=bool)
    if class_height is not None:
        class_height = np.asarray(class_height, dtype=np.float64)
        from_class = np.isfinite(height) & ~(height > 0) & np.isfinite(class_height)
        height = np.where(from_class, class_height, height)
    reason = np.zeros(len(height), dtype=np.uint8)
    reason[~(_polygon_area(x, y) > _MIN_FOOTPRINT_FT2) | ~np.isfinite(height)] = \
        Invalid.DEGENERATE
    front = _det_sign(p) * depth > 0                        # homography.in_front at z = 0
    reason[~front.all(axis=0)] = Invalid.ABOVE_HORIZON
    reason[~finite] = Invalid.NONFINITE
    bad = reason != 0
    if bad.any():
        x, y = np.where(bad, np.nan, x), np.where(bad, np.nan, y)
        height = np.where(bad, np.nan, height)
    return _Plane(x, y, height, reason, from_class & ~bad)


def image_to_state_boxes(corners: np.ndarray, h: np.ndarray, p: np.ndarray,
                         class_height: np.ndarray | None = None) -> StateBoxes:
    """Image boxes (N, 8, 2) px -> footprints on the road plane and heights (App. 1.2).

    Args:
        h, p: (3, 3) and (3, 4), or one per box: (3, 3, N) and (3, 4, N).
        class_height: (N,) ft, each box's class height, used where the fitted height is
            <= 0 (None or NaN: such boxes are DEGENERATE).
    """
    return _image_to_plane(corners, h, p, class_height).state_boxes()


def _plane_to_roadway(plane: _Plane, system: RoadwaySystem) -> RoadwayBoxSet:
    """:func:`state_to_roadway_boxes` on columns, the feet's frames from one search."""
    fx, fy = plane.x, plane.y
    n = fx.shape[1]
    # back-bottom-centres (bbr, bbl), then front-bottom-centres (fbr, fbl)
    cx = np.concatenate([0.5 * (fx[2] + fx[3]), 0.5 * (fx[0] + fx[1])])
    cy = np.concatenate([0.5 * (fy[2] + fy[3]), 0.5 * (fy[0] + fy[1])])
    rp, normal, arc = system.state_to_roadway_frames((cx, cy))
    xb, xf, yb, yf = rp.x[:n], rp.x[n:], rp.y[:n], rp.y[n:]
    direction = system.direction_of(0.5 * (yb + yf))
    # Flip front and back where the corners' labelling disagrees with the side of the road.
    forward = (xf - xb) * direction >= 0
    x = np.where(forward, xb, xf)
    length = np.abs(arc[n:] - arc[:n])
    # left minus right corner, at the back (bbl - bbr) and the front (fbl - fbr)
    sep = np.abs(np.concatenate([fx[3] - fx[2], fx[1] - fx[0]]) * normal[:, 0]
                 + np.concatenate([fy[3] - fy[2], fy[1] - fy[0]]) * normal[:, 1])
    width = 0.5 * (sep[:n] + sep[n:])
    reason = np.maximum(rp.reason[:n], rp.reason[n:])
    reason = np.where((reason == 0) & system.curve.ill_conditioned_between(xb, xf),
                      np.uint8(Invalid.ILL_CONDITIONED), reason)
    reason = np.where(plane.reason != 0, plane.reason, reason)
    degenerate = (reason == 0) & ~((length > 0) & (width > 0) & (plane.height > 0))
    reason = np.where(degenerate, np.uint8(Invalid.DEGENERATE), reason).astype(np.uint8)
    bad = reason != 0
    y = 0.5 * (yb + yf)
    if bad.any():
        x, y, length, width = (np.where(bad, np.nan, a) for a in (x, y, length, width))
    return RoadwayBoxSet(x=x, y=y, length=length, width=width,
                         height=np.where(bad, np.nan, plane.height), direction=direction,
                         reason=reason, height_from_class=plane.height_from_class & ~bad)


def state_to_roadway_boxes(boxes: StateBoxes, system: RoadwaySystem) -> RoadwayBoxSet:
    """Footprints + heights -> roadway boxes (eq. 7-13)."""
    fp = np.asarray(boxes.footprint, dtype=np.float64)
    plane = _Plane(fp[..., 0].T, fp[..., 1].T, boxes.height, boxes.reason,
                   boxes.height_from_class)
    return _plane_to_roadway(plane, system)


def image_to_roadway_boxes(corners: np.ndarray, h: np.ndarray, p: np.ndarray,
                           system: RoadwaySystem, class_height: np.ndarray | None = None
                           ) -> RoadwayBoxSet:
    """Image boxes (N, 8, 2) px -> roadway boxes: :func:`image_to_state_boxes` (one H / P,
    or one per box) then :func:`state_to_roadway_boxes`, on columns with no footprint array
    in between."""
    return _plane_to_roadway(_image_to_plane(corners, h, p, class_height), system)


def roadway_to_state_corners(x: np.ndarray, y: np.ndarray, length: np.ndarray,
                             width: np.ndarray, height: np.ndarray, direction: np.ndarray,
                             system: RoadwaySystem) -> tuple[np.ndarray, np.ndarray]:
    """Roadway boxes (each (N,)) -> state plane corners (N, 8, 3) ft and reasons (N,)."""
    x, y, length, width, height = (np.asarray(a, dtype=np.float64).reshape(-1)
                                   for a in (x, y, length, width, height))
    d = np.where(np.asarray(direction).reshape(-1) >= 0, 1.0, -1.0)
    curve = system.curve
    xf = curve.param_at_arc(curve.arc_length_at(x) + d * length)
    y_left, y_right = y - d * width / 2, y + d * width / 2
    cx = np.stack([xf, xf, x, x], axis=1)              # fbr fbl bbr bbl
    cy = np.stack([y_right, y_left, y_right, y_left], axis=1)
    ground, reason = system.roadway_to_state(cx.ravel(), cy.ravel())
    ground = ground.reshape(-1, 4, 2)
    reason = reason.reshape(-1, 4).max(axis=1)
    reason = np.where((reason == 0) & curve.ill_conditioned_between(x, xf),
                      np.uint8(Invalid.ILL_CONDITIONED), reason)
    bottom = np.concatenate([ground, np.zeros((len(x), 4, 1))], axis=2)
    top = bottom.copy()
    top[..., 2] = height[:, None]
    size_bad = ~((length > 0) & (width > 0) & (height > 0))
    reason = np.where((reason == 0) & size_bad, np.uint8(Invalid.DEGENERATE), reason)
    return np.concatenate([bottom, top], axis=1), reason.astype(np.uint8)


def state_corners_to_image(corners: np.ndarray, p: np.ndarray) -> np.ndarray:
    """State plane corners (N, 8, 3) ft -> image corners (N, 8, 2) px through P."""
    return project_to_image(p, corners)

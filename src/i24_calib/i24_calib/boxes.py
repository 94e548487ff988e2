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

from dataclasses import dataclass

import numpy as np

from i24_calib.homography import apply_homography, in_front, project_to_image
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid

__all__ = [
    "BOTTOM",
    "TOP",
    "RoadwayBoxSet",
    "StateBoxes",
    "image_to_state_boxes",
    "roadway_to_state_corners",
    "state_corners_to_image",
    "state_to_roadway_boxes",
]

BOTTOM = np.array([0, 1, 2, 3])  # fbr fbl bbr bbl
TOP = np.array([4, 5, 6, 7])     # ftr ftl btr btl (each above the matching bottom corner)
_GAUSS_NEWTON_STEPS = 2
_MIN_FOOTPRINT_FT2 = 1.0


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
    height_from_class: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.height_from_class is None:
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
    height_from_class: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.height_from_class is None:
            object.__setattr__(self, "height_from_class", np.zeros(len(self.x), bool))


def _fit_height(p: np.ndarray, footprint: np.ndarray, tops: np.ndarray) -> np.ndarray:
    """Height (N,) whose raised footprint best reprojects onto the top corners (N, 4, 2)."""
    x, y = footprint[..., 0], footprint[..., 1]
    ground = [p[r, 0] * x + p[r, 1] * y + p[r, 3] for r in range(3)]  # each (N, 4)
    up = p[:, 2]
    ox, oy = tops[..., 0], tops[..., 1]
    # Algebraic: (g_x + h u_x) - o_x (g_w + h u_w) = 0 for x and y, least squares in h.
    ex, ey = ground[0] - ox * ground[2], ground[1] - oy * ground[2]
    fx, fy = up[0] - ox * up[2], up[1] - oy * up[2]
    h = -(ex * fx + ey * fy).sum(axis=1) / (fx * fx + fy * fy).sum(axis=1)
    for _ in range(_GAUSS_NEWTON_STEPS):  # geometric error
        w = ground[2] + h[:, None] * up[2]
        px = (ground[0] + h[:, None] * up[0]) / w
        py = (ground[1] + h[:, None] * up[1]) / w
        jx, jy = (up[0] - px * up[2]) / w, (up[1] - py * up[2]) / w
        h = h - ((px - ox) * jx + (py - oy) * jy).sum(axis=1) / (jx * jx + jy * jy).sum(axis=1)
    return h


def _polygon_area(quad: np.ndarray) -> np.ndarray:
    """Area (N,) of the quadrilateral fbr, fbl, bbl, bbr (ft^2), by the shoelace formula."""
    x, y = quad[..., 0], quad[..., 1]
    # ring order 0 -> 1 -> 3 -> 2: diagonals (0, 3) and (1, 2)
    return 0.5 * np.abs((x[:, 0] - x[:, 3]) * (y[:, 1] - y[:, 2])
                        - (x[:, 1] - x[:, 2]) * (y[:, 0] - y[:, 3]))


def image_to_state_boxes(corners: np.ndarray, h: np.ndarray, p: np.ndarray,
                         class_height: np.ndarray | None = None) -> StateBoxes:
    """Image boxes (N, 8, 2) px -> footprints on the road plane and heights (App. 1.2).

    Args:
        class_height: (N,) ft, each box's class height, used where the fitted height is
            <= 0 (None: such boxes are DEGENERATE).
    """
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 8, 2)
    finite = np.isfinite(c).all(axis=(1, 2))
    if not finite.all():
        c = np.where(finite[:, None, None], c, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        footprint, _ = apply_homography(h, c[:, BOTTOM])
        height = _fit_height(p, footprint, c[:, TOP])
    from_class = np.zeros(len(c), dtype=bool)
    if class_height is not None:
        from_class = np.isfinite(height) & ~(height > 0)
        height = np.where(from_class, np.asarray(class_height, dtype=np.float64), height)
    reason = np.zeros(len(c), dtype=np.uint8)
    area = _polygon_area(footprint)
    reason[~(area > _MIN_FOOTPRINT_FT2) | ~np.isfinite(height)] = Invalid.DEGENERATE
    front = in_front(p, np.concatenate([footprint, np.zeros((*footprint.shape[:2], 1))], -1))
    reason[~front.all(axis=1)] = Invalid.ABOVE_HORIZON
    reason[~finite] = Invalid.NONFINITE
    bad = reason != 0
    footprint = np.where(bad[:, None, None], np.nan, footprint)
    return StateBoxes(footprint=footprint, height=np.where(bad, np.nan, height), reason=reason,
                      height_from_class=from_class & ~bad)


def state_to_roadway_boxes(boxes: StateBoxes, system: RoadwaySystem) -> RoadwayBoxSet:
    """Footprints + heights -> roadway boxes (eq. 7-13)."""
    fp = boxes.footprint
    n = len(fp)
    centres = np.concatenate([0.5 * (fp[:, 2] + fp[:, 3]), 0.5 * (fp[:, 0] + fp[:, 1])])
    rp = system.state_to_roadway(centres)
    xb, xf, yb, yf = rp.x[:n], rp.x[n:], rp.y[:n], rp.y[n:]
    direction = system.direction_of(0.5 * (yb + yf))
    # Flip front and back where the corners' labelling disagrees with the side of the road.
    forward = (xf - xb) * direction >= 0
    x = np.where(forward, xb, xf)
    arc = system.curve.arc_length_at(np.concatenate([xb, xf]))
    length = np.abs(arc[n:] - arc[:n])
    _, _, normal = system.curve.frame(np.concatenate([xb, xf]))
    left_minus_right = np.concatenate([fp[:, 3] - fp[:, 2], fp[:, 1] - fp[:, 0]])
    sep = np.abs(np.einsum("ij,ij->i", left_minus_right, normal))
    width = 0.5 * (sep[:n] + sep[n:])
    reason = np.maximum(rp.reason[:n], rp.reason[n:])
    reason = np.where((reason == 0) & system.curve.ill_conditioned_between(xb, xf),
                      np.uint8(Invalid.ILL_CONDITIONED), reason)
    reason = np.where(boxes.reason != 0, boxes.reason, reason)
    degenerate = (reason == 0) & ~((length > 0) & (width > 0) & (boxes.height > 0))
    reason = np.where(degenerate, np.uint8(Invalid.DEGENERATE), reason).astype(np.uint8)
    bad = reason != 0
    x, y, length, width, height = (np.where(bad, np.nan, a) for a in
                                   (x, 0.5 * (yb + yf), length, width, boxes.height))
    return RoadwayBoxSet(x=x, y=y, length=length, width=width, height=height,
                         direction=direction, reason=reason,
                         height_from_class=boxes.height_from_class & ~bad)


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

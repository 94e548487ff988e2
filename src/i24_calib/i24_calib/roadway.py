"""State plane <-> curvilinear roadway coordinates (seed, App. 1.1, eq. 7-13).

Roadway x is the curve parameter of the closest point on the median spline F (ft, arc
length); y is the signed distance from it (ft), EB positive and WB negative, after the
constant-yellow-line shift (:mod:`i24_calib.yellow`) when a gamma table is given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i24_calib.curve import MedianCurve
from i24_calib.validity import Invalid
from i24_calib.yellow import YellowLineOffsets
from i24_msgs_py.errors import CalibrationError

__all__ = ["RoadwayPoints", "RoadwaySystem"]

_PREPARE_POINTS = 8


@dataclass(frozen=True)
class RoadwayPoints:
    """N points in roadway coordinates.

    Attributes:
        x: (N,) ft along the median.  y: (N,) ft across (EB positive).
        reason: (N,) uint8 :class:`~i24_calib.validity.Invalid` codes (0 = valid).
    """

    x: np.ndarray
    y: np.ndarray
    reason: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.reason == 0


@dataclass(frozen=True, eq=False)
class RoadwaySystem:
    """The roadway coordinate system: a median curve, which side is EB, yellow-line table.

    Attributes:
        curve: the median F(u).
        eb_side: +1 if eastbound lies left of F's direction of increasing u, else -1.
        yellow: gamma table for the yellow-line shift, or None for no shift.
    """

    curve: MedianCurve
    eb_side: int = 1
    yellow: YellowLineOffsets | None = None

    def __post_init__(self) -> None:
        if self.eb_side not in (1, -1):
            raise CalibrationError(f"RoadwaySystem: eb_side must be +1 or -1, got {self.eb_side}")

    def state_to_roadway(self, points: np.ndarray) -> RoadwayPoints:
        """State plane (N, 2) ft -> roadway (x, y) ft with validity reasons."""
        closest = self.curve.closest(points)
        y = self.eb_side * closest.cross
        if self.yellow is not None:
            y = self.yellow.to_corrected(closest.u, y)
        return RoadwayPoints(x=closest.u, y=y, reason=closest.reason)

    def state_to_roadway_frames(self, points: np.ndarray | tuple[np.ndarray, np.ndarray]
                                ) -> tuple[RoadwayPoints, np.ndarray, np.ndarray]:
        """:meth:`state_to_roadway` with each foot's unit left normal (N, 2) and arc length
        S(x) (N,) ft (:meth:`MedianCurve.closest_frames`, the bulk path); ``points``
        (N, 2) or its columns (x, y)."""
        feet = self.curve.closest_frames(points)
        closest = feet.closest
        y = self.eb_side * closest.cross
        if self.yellow is not None:
            y = self.yellow.to_corrected(closest.u, y)
        return RoadwayPoints(x=closest.u, y=y, reason=closest.reason), feet.normal, feet.arc

    def roadway_to_state(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roadway (x, y) ft of shape (N,) -> state plane (N, 2) ft and reasons (N,).

        ``F(x) + eb_side * y_raw * n(x)``, n the unit left normal (eq. 10-12); x in an
        ill-conditioned range of the median is flagged ILL_CONDITIONED.
        """
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        y = np.asarray(y, dtype=np.float64).reshape(-1)
        y_raw = self.yellow.to_raw(x, y) if self.yellow is not None else y
        pos, _, normal = self.curve.frame(x)
        out = pos + (self.eb_side * y_raw)[:, None] * normal
        finite = np.isfinite(x) & np.isfinite(y)
        reason = np.zeros(x.shape, dtype=np.uint8)
        reason[self.curve.ill_conditioned_at(x)] = Invalid.ILL_CONDITIONED
        reason[(x < self.curve.u_min) | (x > self.curve.u_max)] = Invalid.BEYOND_END
        reason[np.abs(y_raw) > self.curve.max_offset] = Invalid.TOO_FAR
        reason[~finite] = Invalid.NONFINITE
        return np.where(finite[:, None], out, np.nan), reason

    def prepare(self) -> None:
        """Build the lookup tables made on first use (the closest-point grid, the median's
        conditioning, the gamma table) now, by one round trip of a few points: a real-time
        node calls this at start, so that its first messages do not wait for them."""
        x = np.linspace(self.curve.u_min, self.curve.u_max, _PREPARE_POINTS)
        ground, _ = self.roadway_to_state(x, np.full(_PREPARE_POINTS, 12.0))
        self.state_to_roadway_frames(ground)

    def direction_of(self, y: np.ndarray) -> np.ndarray:
        """+1 (EB) where y >= 0, else -1 (WB), as int8."""
        return np.where(np.asarray(y) >= 0, 1, -1).astype(np.int8)

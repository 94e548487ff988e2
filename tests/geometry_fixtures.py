"""Synthetic geometry with exact answers, shared by the tests of every package."""

from __future__ import annotations

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_calib.curve import MedianCurve
from i24_calib.pinhole import PinholeCamera
from i24_calib.roadway import RoadwaySystem
from i24_calib.yellow import YellowLineOffsets

RADIUS_FT = 3000.0
ARC_FT = 4000.0


def circle_curve(radius: float = RADIUS_FT, length: float = ARC_FT, ds: float = 1.0,
                 centre: tuple[float, float] = (1.77e6, 6.2e5)) -> MedianCurve:
    """A counter-clockwise arc of a circle, parameterized by arc length (exact answers)."""
    u = np.arange(0.0, length + ds / 2, ds)
    theta = u / radius
    pts = np.column_stack([centre[0] + radius * np.sin(theta),
                           centre[1] + radius * (1 - np.cos(theta))])
    tan = np.column_stack([np.cos(theta), np.sin(theta)])
    return MedianCurve(pts, tan, ds=ds)


def make_circle_system() -> RoadwaySystem:
    """EB on the right (-1) of the arc, with a yellow-line table of 10 ft (EB) / 9 ft (WB)."""
    yellow = YellowLineOffsets(0.0, 5.0, np.full(801, 10.0), np.full(801, 9.0))
    return RoadwaySystem(circle_curve(), eb_side=-1, yellow=yellow)


def make_circle_calibration(system: RoadwaySystem) -> Calibration:
    """One camera 110 ft up a pole at x = 2000 ft beside the WB shoulder, looking at the
    road around x = 2250 ft; as on I-24 its EB and WB sides share the camera (consistent
    H and P)."""
    pole, _ = system.roadway_to_state(np.array([2000.0]), np.array([-60.0]))
    target, _ = system.roadway_to_state(np.array([2250.0]), np.array([0.0]))
    cam = PinholeCamera.look_at([*pole[0], 110.0], [*target[0], 0.0], focal_px=800.0)
    sides = {}
    for direction in (1, -1):
        side = CameraSide("P01C01", direction, cam.h, cam.p)
        sides[side.name] = side
    return Calibration(system, sides)

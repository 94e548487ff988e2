"""Labeling one camera-side's correspondences by hand (seed App. 1.5), ROS-free.

A :class:`LabelSession` holds a calibration, the camera-side being labeled, and the point
pairs: a pixel of the camera's frame against the same point in the state plane (ft).  The
page shows, beside the frame, the state plane around the camera: the roadway's median and
lane lines (``lane_lines``, from the calibration's roadway) and the side's existing
correspondences.  Every change of the pairs is fitted by the project's own
:func:`~i24_calib.homography.fit_homography` (eq. 3), with each pair's reprojection error;
:meth:`LabelSession.save` re-fits H and P (:func:`~i24_calib.refit.refit_side`: P's z
column from the stored P's vertical vanishing point) and writes the whole calibration in the
project's format to a new folder (an I-24 MOTION layout is never written to).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_calib.homography import apply_homography, fit_homography
from i24_calib.refit import refit_side
from i24_msgs_py.errors import I24Error

__all__ = ["LANE_WIDTH_FT", "LabelSession"]

LANE_WIDTH_FT = 12.0
#: the state plane shown around the camera: this far along the road each way (ft)
_SPAN_FT = 300.0
_LANES = 6          # lane lines each side of the median


class LabelSession:
    """One side's labeling (see the module's docstring).

    Args:
        calibration: the calibration (either layout; only read).
        camera_id, direction: the side.
        out: the folder :meth:`save` writes (must not exist, nor be the calibration's).
    """

    def __init__(self, calibration: Calibration, camera_id: str, direction: int,
                 out: Path) -> None:
        self.calibration = calibration
        self.side = calibration.side(camera_id, direction)
        self.out = Path(out)
        self.image_pts = np.zeros((0, 2))
        self.state_pts = np.zeros((0, 2))

    def set_pairs(self, pairs: list[list[float]]) -> None:
        """Replace the pairs: each ``[u, v, x, y]`` (px, px, ft, ft)."""
        arr = np.asarray(pairs, dtype=np.float64).reshape(-1, 4)
        if not np.isfinite(arr).all():
            raise I24Error("pairs: every coordinate must be a finite number")
        self.image_pts, self.state_pts = arr[:, :2].copy(), arr[:, 2:].copy()

    def fit(self) -> dict[str, Any]:
        """H of the pairs and each pair's error (ft in the state plane, px in the image);
        ``h`` is None below 4 pairs or for degenerate ones (with the reason)."""
        n = len(self.image_pts)
        if n < 4:
            return {"n": n, "h": None, "reason": f"{n} pair(s): a homography needs 4"}
        try:
            f = fit_homography(self.image_pts, self.state_pts)
        except I24Error as exc:
            return {"n": n, "h": None, "reason": str(exc)}
        return {"n": n, "h": f.h.tolist(), "error_ft": f.error_ft.tolist(),
                "error_px": f.error_px.tolist(), "mean_ft": float(f.error_ft.mean())}

    def view(self) -> dict[str, Any]:
        """What the page draws: the side, its existing correspondences, and the state plane
        lines (median, lanes) over the camera's stretch of road."""
        s = self.side
        existing = (s.state_pts if s.state_pts is not None else np.zeros((0, 2)))
        centre = self._centre_x()
        x = np.linspace(centre - _SPAN_FT, centre + _SPAN_FT, 61)
        lines = []
        for k in range(-_LANES, _LANES + 1):
            offset = np.full_like(x, k * LANE_WIDTH_FT)
            sx, sy = self.calibration.roadway.roadway_to_state(x, offset)
            lines.append({"offset_ft": k * LANE_WIDTH_FT,
                          "points": np.round(np.column_stack([sx, sy]), 3).tolist()})
        image_existing = s.image_pts if s.image_pts is not None else np.zeros((0, 2))
        return {"side": s.name, "lines": lines,
                "existing_state": np.round(existing, 3).tolist(),
                "existing_image": np.round(image_existing, 2).tolist()}

    def _centre_x(self) -> float:
        """Roadway x (ft) at the middle of the side's view (its correspondences' median,
        else its frame's centre through H)."""
        s = self.side
        x = self.calibration.correspondence_x(s.camera_id, s.direction)
        if len(x):
            return float(np.median(x))
        if not s.valid:
            raise I24Error(f"{s.name}: no correspondences and no homography to place the view")
        pts, _ = apply_homography(s.h, np.array([[960.0, 700.0]]))
        return float(self.calibration.roadway.state_to_roadway(pts).x[0])

    def save(self) -> dict[str, Any]:
        """Re-fit the side from the pairs and write the calibration to ``out``."""
        if len(self.image_pts) < 4:
            raise I24Error(f"{len(self.image_pts)} pair(s): label at least 4 before saving")
        if self.out.exists():
            raise I24Error(f"{self.out} exists already: give a new folder")
        side = CameraSide(self.side.camera_id, self.side.direction, self.side.h, self.side.p,
                          self.side.extent, self.image_pts.copy(), self.state_pts.copy())
        fit = refit_side(side)
        sides = {**self.calibration.sides, fit.side.name: fit.side}
        replace(self.calibration, sides=sides).save(self.out)
        return {"saved": str(self.out), "side": fit.side.name, "h": fit.side.h.tolist(),
                "mean_ft": fit.mean_ft, "mean_px": fit.mean_px}

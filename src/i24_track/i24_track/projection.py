"""Image boxes of one camera -> roadway boxes (the core of the roadway projection node).

Each camera has an EB and a WB side with their own homographies.  A box is converted with
each side's H / P; the side whose result is valid, lies on that side of the median and inside
the side's field-of-view extent (when known) wins.  Boxes no side accepts are dropped and
counted by reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_calib.homography_store import HomographyStore
from i24_calib.validity import Invalid
from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray

__all__ = ["ProjectionStats", "TimedCalibration", "project_image_boxes"]

_EXTENT_MARGIN_FT = 20.0


@dataclass
class ProjectionStats:
    """Counts of what happened to the boxes (mutable accumulator, one per caller)."""

    boxes_in: int = 0
    boxes_out: int = 0
    dropped: dict[str, int] = field(default_factory=dict)

    def drop(self, reason: str, n: int) -> None:
        if n:
            self.dropped[reason] = self.dropped.get(reason, 0) + int(n)


def project_image_boxes(boxes: ImageBoxesArray, calibration: Calibration,
                        stats: ProjectionStats | None = None) -> RoadwayBoxesArray:
    """Convert one camera frame's boxes to roadway boxes with ``calibration``."""
    n = len(boxes)
    best = np.full(n, -1)
    results = {}
    reasons = np.full(n, int(Invalid.NO_HOMOGRAPHY))
    for k, d in enumerate((1, -1)):
        name = f"{boxes.camera_id}_{'EB' if d > 0 else 'WB'}"
        side = calibration.sides.get(name)
        if side is None:
            continue
        rb = calibration.image_to_roadway(boxes.camera_id, d, boxes.corners)
        ok = (rb.reason == 0) & (np.sign(rb.y) == d)
        if side.extent is not None:
            x0, x1 = side.extent[0] - _EXTENT_MARGIN_FT, side.extent[1] + _EXTENT_MARGIN_FT
            ok &= (rb.x >= x0) & (rb.x <= x1)
        reasons = np.where(best < 0, np.where(rb.reason != 0, rb.reason, 255), reasons)
        best = np.where((best < 0) & ok, k, best)
        results[k] = rb
    keep = best >= 0
    if stats is not None:
        stats.boxes_in += n
        stats.boxes_out += int(keep.sum())
        for code in np.unique(reasons[~keep]):
            label = "outside_view" if code == 255 else Invalid(int(code)).name.lower()
            stats.drop(label, int((reasons[~keep] == code).sum()))
    cols = {name: np.zeros(n) for name in ("x", "y", "length", "width", "height")}
    direction = np.zeros(n, np.int8)
    for k, rb in results.items():
        sel = best == k
        for name in cols:
            cols[name][sel] = getattr(rb, name)[sel]
        direction[sel] = rb.direction[sel]
    return RoadwayBoxesArray(
        stamp_ns=boxes.stamp_ns, direction=direction[keep], classes=boxes.classes[keep],
        confidences=boxes.confidences[keep],
        camera_ids=np.full(int(keep.sum()), boxes.camera_id, dtype=object),
        **{name: v[keep] for name, v in cols.items()})


class TimedCalibration:
    """A base calibration (roadway system, fields of view) whose homographies come from a
    :class:`HomographyStore` at each stamp (dynamic -> online -> static -> sift -> reference).
    Views are cached per camera and record, so a series with 10 s bins costs one
    :class:`Calibration` per camera and bin."""

    def __init__(self, base: Calibration, store: HomographyStore) -> None:
        self.base = base
        self.store = store
        self._views: dict[tuple[str, int, int], Calibration] = {}

    def changed(self) -> None:
        """Call after adding records to the store (drops the cached views)."""
        self._views.clear()

    def at(self, camera_id: str, stamp_ns: int) -> Calibration | None:
        """``camera_id``'s sides valid at ``stamp_ns`` (None: no side has a homography)."""
        found = {d: self.store.lookup(camera_id, d, stamp_ns).record for d in (1, -1)}
        key = (camera_id, id(found[1]), id(found[-1]))
        if key not in self._views:
            sides = {}
            for d, rec in found.items():
                if rec is None:
                    continue
                base = self.base.sides.get(f"{camera_id}_{'EB' if d > 0 else 'WB'}")
                side = CameraSide(camera_id, d, rec.h, rec.p, base.extent if base else None)
                sides[side.name] = side
            if not sides:
                return None
            self._views[key] = Calibration(self.base.roadway, sides, self.base.class_sizes)
        return self._views[key]

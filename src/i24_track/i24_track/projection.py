"""Image boxes of one camera -> roadway boxes (the core of the roadway projection node).

Each camera has an EB and a WB side with their own homographies.  A box is converted with
each side's H / P; the side whose result is valid, lies on that side of the median and inside
the side's field-of-view extent (when known) wins.  Boxes no side accepts are dropped and
counted by reason.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_calib.homography_store import HomographyStore
from i24_calib.validity import Invalid
from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray
from i24_msgs_py.classes import NUM_CLASSES
from i24_msgs_py.errors import I24Error

__all__ = ["ProjectionStats", "TimedCalibration", "project_corners", "project_image_boxes",
           "project_image_frames"]

_EXTENT_MARGIN_FT = 20.0


@dataclass
class ProjectionStats:
    """Counts of what happened to the boxes (mutable accumulator, one per caller), and what
    the bag reader reported on the way (a truncated file, a chunk that failed its CRC)."""

    boxes_in: int = 0
    boxes_out: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    height_from_class: int = 0   # kept boxes whose fitted height was <= 0

    def drop(self, reason: str, n: int) -> None:
        if n:
            self.dropped[reason] = self.dropped.get(reason, 0) + int(n)


def project_image_boxes(boxes: ImageBoxesArray, calibration: Calibration,
                        stats: ProjectionStats | None = None) -> RoadwayBoxesArray:
    """Convert one camera frame's boxes to roadway boxes with ``calibration``."""
    return project_image_frames([boxes], calibration, stats)[0]


def project_image_frames(frames: Sequence[ImageBoxesArray], calibration: Calibration,
                         stats: ProjectionStats | None = None) -> list[RoadwayBoxesArray]:
    """Convert several frames of one camera, all under ``calibration``, in one vectorized
    pass (offline, most of the cost of a frame of a few boxes is per call): one
    RoadwayBoxesArray per frame, in order."""
    if not frames:
        return []
    camera_id = frames[0].camera_id
    if any(f.camera_id != camera_id for f in frames):
        raise I24Error(f"project_image_frames: frames of several cameras ({camera_id}, ...)")
    counts = np.array([len(f) for f in frames])
    corners = np.concatenate([f.corners for f in frames])
    classes = np.concatenate([f.classes for f in frames])
    confidences = np.concatenate([f.confidences for f in frames])
    cols, direction, keep = project_corners(camera_id, corners, classes, calibration, stats)
    frame_of = np.repeat(np.arange(len(frames)), counts)[keep]
    bounds = np.searchsorted(frame_of, np.arange(1, len(frames)))
    out_cols = {name: np.split(v[keep], bounds) for name, v in cols.items()}
    out_dir, out_cls, out_conf = (np.split(v[keep], bounds)
                                  for v in (direction, classes, confidences))
    return [RoadwayBoxesArray(
        stamp_ns=f.stamp_ns, direction=out_dir[k], classes=out_cls[k],
        confidences=out_conf[k], camera_ids=np.full(len(out_dir[k]), camera_id, dtype=object),
        **{name: v[k] for name, v in out_cols.items()}) for k, f in enumerate(frames)]


def project_corners(camera_id: str, corners: np.ndarray, classes: np.ndarray,
                    calibration: Calibration, stats: ProjectionStats | None
                    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Roadway columns (N,) (``x``, ``y``, ``length``, ``width``, ``height``) of one
    camera's boxes (N, 8, 2) px, their direction (N,), and which are kept (N,) bool (a box
    whose fitted height is <= 0 takes its class's height, counted): the bulk core."""
    n = len(corners)
    best = np.full(n, -1)
    results = {}
    # the class-height fallback needs known class ids (a malformed message keeps the old rule)
    fallback = classes if np.isin(classes, np.arange(NUM_CLASSES)).all() else None
    reasons = np.full(n, int(Invalid.NO_HOMOGRAPHY))
    for k, d in enumerate((1, -1)):
        name = f"{camera_id}_{'EB' if d > 0 else 'WB'}"
        side = calibration.sides.get(name)
        if side is None:
            continue
        rb = calibration.image_to_roadway(camera_id, d, corners, fallback)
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
        stats.height_from_class += int(sum(
            (rb.height_from_class & (best == k)).sum() for k, rb in results.items()))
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
    return cols, direction, keep


class TimedCalibration:
    """A base calibration (roadway system, fields of view) whose homographies come from a
    :class:`HomographyStore` at each stamp (dynamic -> online -> static -> sift -> reference).
    Views are cached per camera and record, so a series with 10 s bins costs one
    :class:`Calibration` per camera and bin; the last answer per camera is reused until the
    next start or end of any of its records (a lookup per message costs more than the
    message's projection)."""

    def __init__(self, base: Calibration, store: HomographyStore) -> None:
        self.base = base
        self.store = store
        self._views: dict[tuple[str, int, int], Calibration] = {}
        self._last: dict[str, tuple[int, int, Calibration | None]] = {}
        self._bounds: dict[str, list[int]] | None = None

    def changed(self) -> None:
        """Call after adding records to the store (drops the cached views)."""
        self._views.clear()
        self._last.clear()
        self._bounds = None

    def _span(self, camera_id: str, stamp_ns: int) -> tuple[int, int]:
        """The interval around ``stamp_ns`` in which no record of the camera starts or
        ends (every lookup in it has the same answer)."""
        if self._bounds is None:
            bounds: dict[str, set[int]] = {}
            for r in self.store.records():
                edges = bounds.setdefault(r.camera_id, set())
                edges.add(r.valid_from_ns)
                if r.valid_until_ns:
                    edges.add(r.valid_until_ns)
            self._bounds = {c: sorted(e) for c, e in bounds.items()}
        edges = self._bounds.get(camera_id, [])
        i = bisect.bisect_right(edges, stamp_ns)
        lo = edges[i - 1] if i else -(2**63)
        hi = edges[i] if i < len(edges) else 2**63 - 1
        return lo, hi

    def at(self, camera_id: str, stamp_ns: int) -> Calibration | None:
        """``camera_id``'s sides valid at ``stamp_ns`` (None: no side has a homography)."""
        last = self._last.get(camera_id)
        if last is not None and last[0] <= stamp_ns < last[1]:
            return last[2]
        lo, hi = self._span(camera_id, stamp_ns)
        view = self._lookup(camera_id, stamp_ns)
        self._last[camera_id] = (lo, hi, view)
        return view

    def _lookup(self, camera_id: str, stamp_ns: int) -> Calibration | None:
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

"""Image boxes of one camera -> roadway boxes (the core of the roadway projection node).

Each camera has an EB and a WB side with their own homographies.  A box is converted with
each side's H / P; the side whose result is valid, lies on that side of the median and inside
the side's field-of-view extent (when known) wins.  Boxes no side accepts are dropped and
counted by reason.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from i24_calib.boxes import RoadwayBoxSet, image_to_roadway_boxes
from i24_calib.calibration import Calibration, CameraSide
from i24_calib.homography_store import HomographyStore
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid
from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray
from i24_msgs_py.classes import NUM_CLASSES
from i24_msgs_py.errors import I24Error

__all__ = ["ProjectionStats", "TimedCalibration", "project_corners", "project_frames_corners",
           "project_image_boxes", "project_image_frames"]

_EXTENT_MARGIN_FT = 20.0
_CHUNK = 8192   # boxes per vectorized pass (the working set stays in cache)
_BOX_COLUMNS = ("x", "y", "length", "width", "height")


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
    return project_frames_corners([camera_id], [calibration], np.array([len(corners)]),
                                  corners, classes, stats)


@dataclass(frozen=True)
class _SideTable:
    """The camera-sides of one direction that a batch of frames uses, stacked.

    Attributes:
        h: (S, 3, 3), p: (S, 3, 4) their matrices.  valid: (S,) finite homography.
        lo, hi: (S,) ft, the field of view's x range with its margin (-inf, inf: unknown).
        of_frame: (F,) int, each frame's side in the table (-1: the frame's camera has none).
    """

    h: np.ndarray
    p: np.ndarray
    valid: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    of_frame: np.ndarray

    @classmethod
    def of(cls, camera_ids: Sequence[str], views: Sequence[Calibration],
           direction: int) -> _SideTable:
        index: dict[int, int] = {}
        sides: list[CameraSide] = []
        of_frame = np.full(len(views), -1)
        suffix = "_EB" if direction > 0 else "_WB"
        for k, (camera_id, view) in enumerate(zip(camera_ids, views, strict=True)):
            side = view.sides.get(camera_id + suffix)
            if side is not None:
                of_frame[k] = index.setdefault(id(side), len(sides))
                if of_frame[k] == len(sides):
                    sides.append(side)
        ext = np.array([s.extent[:2] if s.extent is not None else (-np.inf, np.inf)
                        for s in sides], dtype=np.float64).reshape(-1, 2)
        return cls(np.array([s.h for s in sides]).reshape(-1, 3, 3),
                   np.array([s.p for s in sides]).reshape(-1, 3, 4),
                   np.array([s.valid for s in sides], dtype=bool),
                   ext[:, 0] - _EXTENT_MARGIN_FT, ext[:, 1] + _EXTENT_MARGIN_FT, of_frame)


def _project_side(table: _SideTable, side: np.ndarray, corners: np.ndarray,
                  heights: np.ndarray, roadway: RoadwaySystem) -> RoadwayBoxSet:
    """Boxes (M, 8, 2) px, each through its side ``side`` (M,) of ``table`` (a side with a
    valid homography), in chunks of :data:`_CHUNK` boxes."""
    parts = []
    for lo in range(0, len(side), _CHUNK):
        s = side[lo:lo + _CHUNK]
        if (s == s[0]).all():   # one side: its matrices as they are, the common case
            h, p = table.h[s[0]], table.p[s[0]]
        else:
            h, p = np.moveaxis(table.h[s], 0, -1), np.moveaxis(table.p[s], 0, -1)
        parts.append(image_to_roadway_boxes(corners[lo:lo + _CHUNK], h, p, roadway,
                                            heights[lo:lo + _CHUNK]))
    return RoadwayBoxSet(*(np.concatenate([getattr(r, f.name) for r in parts])
                           for f in fields(RoadwayBoxSet)))


def _fallback_heights(views: Sequence[Calibration], counts: np.ndarray,
                      classes: np.ndarray) -> np.ndarray:
    """(N,) ft class height of each box for the height fallback; NaN for every box of a
    frame with an unknown class id (a malformed message keeps the old rule: DEGENERATE)."""
    cls = np.asarray(classes).reshape(-1)
    frame = np.repeat(np.arange(len(counts)), counts)
    unknown = ~np.isin(cls, np.arange(NUM_CLASSES))
    ok = ~np.isin(frame, frame[unknown]) if unknown.any() else np.ones(len(cls), bool)
    heights = np.full(len(cls), np.nan)
    if ok.any():
        heights[ok] = views[0].class_heights(cls[ok])
    return heights


def project_frames_corners(camera_ids: Sequence[str], views: Sequence[Calibration],
                           counts: np.ndarray, corners: np.ndarray, classes: np.ndarray,
                           stats: ProjectionStats | None = None
                           ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """:func:`project_corners` of several frames of any cameras in one vectorized pass per
    direction (each box through its own camera-side's H and P): frame k holds ``counts[k]``
    of the boxes (N, 8, 2) px, taken by camera ``camera_ids[k]`` and converted with
    ``views[k]`` (all views of one roadway system and class sizes, as
    :class:`TimedCalibration`'s).  Equal to concatenating :func:`project_corners` per frame.
    """
    counts = np.asarray(counts, np.int64)
    corners = np.asarray(corners, dtype=np.float64).reshape(-1, 8, 2)
    n = len(corners)
    if int(counts.sum()) != n or len(camera_ids) != len(counts) or len(views) != len(counts):
        raise I24Error(f"project_frames_corners: {len(counts)} frames with {counts.sum()} "
                       f"boxes, {len(camera_ids)} camera ids, {len(views)} views, {n} boxes")
    if not len(counts):
        return ({name: np.zeros(0) for name in _BOX_COLUMNS}, np.zeros(0, np.int8),
                np.zeros(0, bool))
    roadway = views[0].roadway
    if any(v.roadway is not roadway for v in views):
        raise I24Error("project_frames_corners: views of several roadway systems")
    heights = _fallback_heights(views, counts, classes)
    best, reasons = np.full(n, -1), np.full(n, int(Invalid.NO_HOMOGRAPHY))
    results: dict[int, tuple[np.ndarray, RoadwayBoxSet]] = {}
    for k, d in enumerate((1, -1)):
        table = _SideTable.of(camera_ids, views, d)
        side = np.repeat(table.of_frame, counts)
        has = side >= 0
        has[has] = table.valid[side[has]]
        # a side without a homography accepts nothing: its boxes still open say so
        reasons[(side >= 0) & ~has & (best < 0)] = Invalid.NO_HOMOGRAPHY
        if not has.any():
            continue
        rb = _project_side(table, side[has], corners[has], heights[has], roadway)
        ok = (rb.reason == 0) & (np.sign(rb.y) == d) & (rb.x >= table.lo[side[has]]) & \
            (rb.x <= table.hi[side[has]])
        open_ = best[has] < 0
        reasons[has] = np.where(open_, np.where(rb.reason != 0, rb.reason, 255), reasons[has])
        best[has] = np.where(open_ & ok, k, best[has])
        results[k] = (has, rb)
    keep = best >= 0
    cols = {name: np.zeros(n) for name in _BOX_COLUMNS}
    direction = np.zeros(n, np.int8)
    from_class = 0
    for k, (has, rb) in results.items():
        sel = best[has] == k
        at = np.flatnonzero(has)[sel]
        for name in cols:
            cols[name][at] = getattr(rb, name)[sel]
        direction[at] = rb.direction[sel]
        from_class += int(rb.height_from_class[sel].sum())
    if stats is not None:
        stats.boxes_in += n
        stats.boxes_out += int(keep.sum())
        stats.height_from_class += from_class
        for code in np.unique(reasons[~keep]):
            label = "outside_view" if code == 255 else Invalid(int(code)).name.lower()
            stats.drop(label, int((reasons[~keep] == code).sum()))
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
                marks = bounds.setdefault(r.camera_id, set())
                marks.add(r.valid_from_ns)
                if r.valid_until_ns:
                    marks.add(r.valid_until_ns)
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

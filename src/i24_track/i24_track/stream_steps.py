"""A bag's per-camera image boxes as tracker steps, streamed in bounded memory.

Messages are decoded straight into arrays (:func:`~i24_msgs_py.cdr.image_boxes_columns`,
no container per message) and gathered for ``window`` messages; each window is projected
per camera and homography view in one vectorized call
(:func:`~i24_track.projection.project_corners`), its boxes put back in bag order and cut
into steps (:func:`~i24_track.step.step_key`).  A window's newest ``reorder_s`` are held
for the next one, so messages a little out of order (a recorder's interleaving) still land
in their step; a box whose step was already handed out is dropped and counted as ``late``.
The steps equal :func:`~i24_track.step.group_steps` of every message's projection: each step
holds the boxes of its messages in bag order, stamped with its newest message's stamp (an
empty message still makes its step).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cdr import image_boxes_columns
from i24_msgs_py.errors import FieldError, I24Error
from i24_track.projection import ProjectionStats, TimedCalibration, project_corners
from i24_track.step import Step

__all__ = ["REORDER_S", "WINDOW_MESSAGES", "stream_image_steps"]

#: Messages gathered before they are projected together.
WINDOW_MESSAGES = 100_000
#: The newest seconds of a window held back for messages still to come.
REORDER_S = 1.0
_COLUMNS = ("x", "y", "length", "width", "height")


@dataclass
class _Window:
    """Messages gathered since the last projection, by homography view."""

    views: dict[int, tuple[str, Calibration, list[int]]] = field(default_factory=dict)
    corners: dict[int, list[np.ndarray]] = field(default_factory=dict)
    classes: dict[int, list[np.ndarray]] = field(default_factory=dict)
    conf: dict[int, list[np.ndarray]] = field(default_factory=dict)
    stamps: list[int] = field(default_factory=list)        # per message in the window

    def add(self, cal: Calibration, camera_id: str, stamp: int, corners: np.ndarray,
            classes: np.ndarray, conf: np.ndarray) -> None:
        key = id(cal)
        if key not in self.views:
            self.views[key] = (camera_id, cal, [])
            self.corners[key], self.classes[key], self.conf[key] = [], [], []
        self.views[key][2].append(len(self.stamps))
        self.stamps.append(stamp)
        self.corners[key].append(corners)
        self.classes[key].append(classes)
        self.conf[key].append(conf)


@dataclass
class _Boxes:
    """Projected boxes as columns, in bag order, with their message's stamp and step."""

    cols: dict[str, np.ndarray]
    stamp: np.ndarray
    key: np.ndarray

    @classmethod
    def empty(cls) -> _Boxes:
        cols = {k: np.zeros(0) for k in _COLUMNS}
        cols |= {"direction": np.zeros(0, np.int8), "classes": np.zeros(0, np.uint8),
                 "confidences": np.zeros(0, np.float32), "camera": np.zeros(0, np.int32)}
        return cls(cols, np.zeros(0, np.int64), np.zeros(0, np.int64))

    def take(self, sel: np.ndarray) -> _Boxes:
        return _Boxes({k: v[sel] for k, v in self.cols.items()}, self.stamp[sel],
                      self.key[sel])

    def __add__(self, other: _Boxes) -> _Boxes:
        return _Boxes({k: np.concatenate([v, other.cols[k]]) for k, v in self.cols.items()},
                      np.concatenate([self.stamp, other.stamp]),
                      np.concatenate([self.key, other.key]))


def _keys(stamps: np.ndarray, step_ns: int) -> np.ndarray:
    return stamps if step_ns <= 0 else stamps // step_ns * step_ns


def _project_window(window: _Window, step_ns: int, cameras: dict[str, int],
                    stats: ProjectionStats | None) -> _Boxes:
    """Every box of the window projected, in bag order (message order, then box order);
    ``cameras``: camera id -> number (grows with new cameras)."""
    parts, msgs, within = [], [], []
    all_stamps = np.asarray(window.stamps, np.int64)
    for key, (camera_id, cal, index) in window.views.items():
        counts = np.array([len(c) for c in window.classes[key]])
        corners = np.concatenate(window.corners[key]).reshape(-1, 8, 2)
        classes = np.concatenate(window.classes[key])
        conf = np.concatenate(window.conf[key])
        cols, direction, keep = project_corners(camera_id, corners, classes, cal, stats)
        msg = np.repeat(np.asarray(index, np.int64), counts)
        box = np.arange(len(msg)) - np.repeat(np.cumsum(counts) - counts, counts)
        cols = {k: v[keep] for k, v in cols.items()}
        cols |= {"direction": direction[keep], "classes": classes[keep],
                 "confidences": conf[keep],
                 "camera": np.full(int(keep.sum()), cameras.setdefault(camera_id,
                                                                        len(cameras)),
                                   np.int32)}
        parts.append(cols)
        msgs.append(msg[keep])
        within.append(box[keep])
    if not parts:
        return _Boxes.empty()
    msg = np.concatenate(msgs)
    order = np.lexsort((np.concatenate(within), msg))
    stamp = all_stamps[msg[order]]
    return _Boxes({k: np.concatenate([p[k] for p in parts])[order] for k in parts[0]},
                  stamp, _keys(stamp, step_ns))


class _StepCutter:
    """Cuts projected boxes into steps, holding back the window's newest ``reorder_ns``."""

    def __init__(self, step_ns: int, reorder_ns: int, stats: ProjectionStats | None) -> None:
        self.step_ns, self.reorder_ns, self.stats = step_ns, reorder_ns, stats
        self.cameras: dict[str, int] = {}      # camera id -> number in the boxes' columns
        self._names = np.zeros(0, object)
        self.held = _Boxes.empty()
        self.held_msgs: dict[int, int] = {}    # step key -> newest message stamp
        self.done_key: int | None = None       # the last step handed out

    def add(self, boxes: _Boxes, msg_stamps: np.ndarray, final: bool) -> list[Step]:
        keys = _keys(msg_stamps, self.step_ns)
        if self.done_key is not None:   # their step was handed out: too late to join it
            late = boxes.key <= self.done_key
            if late.any() and self.stats is not None:
                self.stats.drop("late", int(late.sum()))
            boxes = boxes.take(~late)
            fresh = keys > self.done_key
            keys, msg_stamps = keys[fresh], msg_stamps[fresh]
        for k, t in zip(keys.tolist(), msg_stamps.tolist(), strict=True):
            if t > self.held_msgs.get(k, -1):
                self.held_msgs[k] = t
        boxes = self.held + boxes
        if not self.held_msgs:
            self.held = boxes
            return []
        newest = max(self.held_msgs)
        cut = None if final else newest - self.reorder_ns
        ready = sorted(k for k in self.held_msgs if cut is None or k < cut)
        if not ready:
            self.held = boxes
            return []
        out_sel = boxes.key <= ready[-1]
        out = boxes.take(out_sel)
        self.held = boxes.take(~out_sel)
        order = np.argsort(out.key, kind="stable")
        out = out.take(order)
        if len(self._names) != len(self.cameras):
            self._names = np.array(list(self.cameras), dtype=object)
        bounds = np.searchsorted(out.key, ready, side="left").tolist() + [len(out.key)]
        steps = []
        for i, k in enumerate(ready):
            sel = slice(bounds[i], bounds[i + 1])
            stamp = self.held_msgs.pop(k)
            cols = {c: v[sel] for c, v in out.cols.items()}
            cols["camera_ids"] = self._names[cols.pop("camera")]
            boxes_k = RoadwayBoxesArray(stamp_ns=stamp, **cols)
            steps.append(Step(boxes_k, out.stamp[sel]))
        self.done_key = ready[-1]
        return steps


def stream_image_steps(bag: BagReader, topics: list[str], timed: TimedCalibration,
                       stats: ProjectionStats | None = None, step_s: float = 0.0,
                       window: int = WINDOW_MESSAGES, reorder_s: float = REORDER_S,
                       progress=None) -> Iterator[Step]:
    """The steps of the bag's image boxes on ``topics``, projected with ``timed`` (see the
    module docstring); ``progress``: an optional tqdm bar updated per message."""
    step_ns = int(round(step_s * 1e9))
    cutter = _StepCutter(step_ns, int(round(reorder_s * 1e9)), stats)
    gathered = _Window()
    for raw in bag.messages(topics):
        try:
            stamp, camera_id, corners, classes, conf = image_boxes_columns(raw.data)
        except FieldError as exc:
            raise I24Error(f"{bag.path}: topic {raw.topic}: {exc}") from None
        if progress is not None:
            progress.update()
        cal = timed.at(camera_id, stamp)
        if cal is None:
            if stats is not None:
                stats.boxes_in += len(classes)
                stats.drop("no_homography", len(classes))
            continue
        gathered.add(cal, camera_id, stamp, corners, classes, conf)
        if len(gathered.stamps) >= window:
            yield from cutter.add(_project_window(gathered, step_ns, cutter.cameras, stats),
                                  np.asarray(gathered.stamps, np.int64), final=False)
            gathered = _Window()
    yield from cutter.add(_project_window(gathered, step_ns, cutter.cameras, stats),
                          np.asarray(gathered.stamps, np.int64), final=True)

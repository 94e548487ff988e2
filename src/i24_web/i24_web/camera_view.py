"""View (c) of the live page: one camera's newest frame, its detector's boxes of that frame,
and the tracks projected back into it through the homography in force (ROS-free).

Tracks are projected with the camera-side's P (seed App. 1.4: the roadway box's 8 corners
through the state plane into the image, :meth:`~i24_calib.calibration.Calibration.
roadway_to_image`), where P is the calibration's until a ``/i24/homography`` record of the
side arrives, then that record's: what the projector uses for the same frame.  Only the
tracks of the frame's stamp (else the newest before it) within ``span_ft`` of the camera's
stretch of road are drawn.
"""

from __future__ import annotations

import base64
import threading
from collections import OrderedDict
from dataclasses import replace
from typing import Any

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import HomographyRecord, ImageBoxesArray, TracksArray

__all__ = ["CameraView"]

_KEEP_STAMPS = 50        # tracks kept to pair with a frame that comes late


class CameraView:
    """The frame, boxes and projected tracks of ``camera`` (see the module's docstring).

    Args:
        calibration: for projecting the tracks back (None: boxes only).
        span_ft: tracks whose centre is this far from the camera's road centre are drawn.
    """

    def __init__(self, camera: str, calibration: Calibration | None = None,
                 span_ft: float = 600.0) -> None:
        self.camera, self.span_ft = camera, span_ft
        self.calibration = calibration
        self.sides = ([] if calibration is None else
                      [d for d in (1, -1) if f"{camera}_{'EB' if d > 0 else 'WB'}"
                       in calibration.sides and calibration.side(camera, d).valid])
        self.centre_x = self._centre_x() if self.sides else None
        self.image: tuple[int, bytes] | None = None
        self.boxes: dict[int, ImageBoxesArray] = {}
        self.tracks: OrderedDict[int, TracksArray] = OrderedDict()
        self.sources: dict[int, str] = {}
        self._sent_stamp: int | None = None
        self._lock = threading.Lock()

    def _centre_x(self) -> float | None:
        assert self.calibration is not None
        x = self.calibration.correspondence_x(self.camera, valid_only=True)
        return float(np.median(x)) if len(x) else None

    def set_homography(self, record: HomographyRecord) -> None:
        """A ``/i24/homography`` record: the side's H and P from now on."""
        if self.calibration is None or record.camera_id != self.camera or not record.valid:
            return
        d = int(record.direction)
        with self._lock:
            side = replace(self.calibration.side(self.camera, d), h=record.h, p=record.p)
            self.calibration = replace(self.calibration,
                                       sides={**self.calibration.sides, side.name: side})
            self.sources[d] = record.source.name.lower()
            if d not in self.sides:
                self.sides.append(d)

    def add_image(self, stamp_ns: int, jpeg: bytes) -> None:
        with self._lock:
            self.image = (stamp_ns, jpeg)

    def add_boxes(self, boxes: ImageBoxesArray) -> None:
        with self._lock:
            self.boxes = {int(boxes.stamp_ns): boxes, **{
                k: v for k, v in self.boxes.items() if k > boxes.stamp_ns - 5_000_000_000}}

    def add_tracks(self, tracks: TracksArray) -> None:
        with self._lock:
            self.tracks[int(tracks.stamp_ns)] = tracks
            while len(self.tracks) > _KEEP_STAMPS:
                self.tracks.popitem(last=False)

    def _tracks_at(self, stamp: int) -> TracksArray | None:
        older = [s for s in self.tracks if s <= stamp]
        return self.tracks[max(older)] if older else None

    def _projected(self, tracks: TracksArray) -> dict[str, Any]:
        assert self.calibration is not None
        out: dict[str, list[Any]] = {"id": [], "d": [], "corners": []}
        centre = tracks.x + tracks.direction * tracks.length.astype(float) / 2
        near = (np.abs(centre - self.centre_x) <= self.span_ft if self.centre_x is not None
                else np.ones(len(tracks), bool))
        for d in self.sides:
            sel = np.flatnonzero(near & (tracks.direction == d))
            if not len(sel):
                continue
            t = tracks.select(sel)
            corners, reason = self.calibration.roadway_to_image(
                self.camera, d, t.x, t.y, t.length, t.width, t.height, t.direction)
            ok = (reason == 0) & np.isfinite(corners).all(axis=(1, 2))
            out["id"] += t.ids[ok].astype(np.int64).tolist()
            out["d"] += [d] * int(ok.sum())
            out["corners"] += np.round(corners[ok], 1).tolist()
        return out

    def frame(self) -> dict[str, Any] | None:
        """The newest frame with its boxes and projected tracks, once per frame (None:
        no frame since the last call)."""
        with self._lock:
            if self.image is None or self.image[0] == self._sent_stamp:
                return None
            stamp, jpeg = self.image
            self._sent_stamp = stamp
            boxes = self.boxes.get(stamp)
            tracks = self._tracks_at(stamp) if self.calibration is not None else None
            return {"camera": self.camera, "stamp": stamp / 1e9,
                    "jpeg": base64.b64encode(jpeg).decode(),
                    "boxes": [] if boxes is None else np.round(boxes.corners, 1).tolist(),
                    "tracks": self._projected(tracks) if tracks is not None else None,
                    "tracks_stamp": None if tracks is None else tracks.stamp_ns / 1e9,
                    "sources": {("EB" if d > 0 else "WB"): s for d, s in self.sources.items()}}

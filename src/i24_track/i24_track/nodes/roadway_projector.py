"""``i24-roadway-projector``: every camera's image boxes -> roadway boxes.

Subscribes ``/i24/<cam>/boxes_image`` for the ``cameras`` parameter and publishes one
``/i24/roadway/boxes`` message per camera frame, in each camera's order.  Messages are
taken raw and handled in batches (:class:`~i24_msgs_py.nodes.inbox.RawInbox`: every
``batch_period_s``, or at ``batch_max_messages``): the batch's boxes of all cameras are
projected in one vectorized pass (:func:`~i24_track.projection.project_frames_corners`),
each through the homography valid at its frame's stamp (kept from the latched
``/i24/homography`` topic, fallback dynamic -> static -> reference); boxes outside their
camera-side's field of view are dropped and counted.  A camera without a valid homography
has its frames dropped and counted; the others are unaffected.  ``multi_camera_topics``
adds ``ImageBoxesBatch`` topics (several cameras' frames a message, from a multi-camera
detector process), handled the same way.

Parameters: :mod:`i24_track.projector_params` (defaults and schema in ``config/`` and
``schema/``).

Loops per message (not per box), bounded by the batch: decoding each message's header into
array views, the homography lookup (a cached dict hit), encoding and publishing each frame.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rclpy.node import Node

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_msgs.msg import Homography, ImageBoxes, ImageBoxesBatch, RoadwayBoxes
from i24_msgs_py.cdr import (
    encode_roadway_columns,
    image_boxes_batch_frames,
    image_boxes_columns,
)
from i24_msgs_py.convert import from_msg
from i24_msgs_py.errors import FieldError
from i24_msgs_py.nodes.inbox import RawInbox
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import (
    HOMOGRAPHY_TOPIC,
    ROADWAY_BOXES_TOPIC,
    QosKind,
    boxes_topic,
    qos_profile,
)
from i24_track.projection import ProjectionStats, TimedCalibration, project_frames_corners
from i24_track.projector_params import NODE_NAME, ProjectorSettings

__all__ = ["RoadwayProjector", "main"]

_COLUMNS = ("x", "y", "length", "width", "height")


class RoadwayProjector(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = s = declare_settings(self, ProjectorSettings)
        folder, period, most = s.calibration, s.batch_period_s, s.batch_max_messages
        if not folder:
            raise ParameterError(f"node {self.get_name()}: parameter 'calibration' is required")
        self.base = Calibration.load(folder)
        self.base.roadway.prepare()   # the first messages should not wait for lookup tables
        self.cameras = list(s.cameras) or self.base.camera_ids
        unknown = sorted(set(self.cameras) - set(self.base.camera_ids))
        if unknown:
            raise ParameterError(f"node {self.get_name()}: cameras: {', '.join(unknown)} not "
                                 f"in the calibration {folder} ({len(self.base.camera_ids)} "
                                 "cameras)")
        self.store = HomographyStore()
        self.timed = TimedCalibration(self.base, self.store)
        self.diag = Diagnostics(self)
        self.stats = ProjectionStats()
        self.pub = self.create_publisher(RoadwayBoxes, ROADWAY_BOXES_TOPIC,
                                         qos_profile(QosKind.FAN_IN))
        self.create_subscription(Homography, HOMOGRAPHY_TOPIC, self.on_homography,
                                 qos_profile(QosKind.LATCHED))
        self.inbox = RawInbox(self, ImageBoxes, [boxes_topic(c) for c in self.cameras],
                              qos_profile(QosKind.STREAM), self.on_batch, period, most)
        self.multi = RawInbox(self, ImageBoxesBatch, list(s.multi_camera_topics),
                              qos_profile(QosKind.STREAM), self.on_multi, period, most)

    def on_homography(self, msg: Homography) -> None:
        self.store.add([from_msg(msg)])
        self.timed.changed()
        self.diag.count("homographies_in")

    def _decode(self, inbox: RawInbox, batch: list[tuple[int, bytes]],
                decode: Callable[[bytes], list[tuple]]) -> list[tuple]:
        """The batch's frames as (stamp, camera, corners, classes, confidences, view)."""
        frames = []
        for index, data in batch:
            try:
                decoded = decode(data)
            except FieldError as exc:
                self.diag.count("malformed")
                self.get_logger().warning(f"{inbox.subscriptions[index].topic_name}: "
                                          f"dropped a malformed message: {exc}")
                continue
            for stamp, cam, corners, classes, conf in decoded:
                view = self.timed.at(cam, stamp)
                if view is None:
                    self.diag.count("dropped_no_homography", len(classes))
                    continue
                frames.append((stamp, cam, corners, classes, conf, view))
        return frames

    def on_batch(self, batch: list[tuple[int, bytes]]) -> None:
        """Per-camera ImageBoxes messages."""
        self.diag.count("messages_in", len(batch))
        self._project(self._decode(self.inbox, batch,
                                   lambda data: [image_boxes_columns(data)]))

    def on_multi(self, batch: list[tuple[int, bytes]]) -> None:
        """ImageBoxesBatch messages, each several cameras' frames."""
        self.diag.count("multi_messages_in", len(batch))
        self._project(self._decode(self.multi, batch, image_boxes_batch_frames))

    def _project(self, frames: list[tuple]) -> None:
        """All frames' boxes in one pass; one RoadwayBoxes per frame, in order."""
        if not frames:
            return
        stamps, cams, corners, classes, conf, views = zip(*frames, strict=True)
        counts = np.array([len(c) for c in classes])
        classes_all, conf_all = np.concatenate(classes), np.concatenate(conf)
        cols, direction, keep = project_frames_corners(
            cams, views, counts, np.concatenate(corners), classes_all, self.stats)
        frame_of = np.repeat(np.arange(len(frames)), counts)
        ends = np.cumsum(np.bincount(frame_of[keep], minlength=len(frames))).tolist()
        columns = {k: v[keep] for k, v in cols.items()}
        columns |= {"direction": direction[keep], "classes": classes_all[keep],
                    "confidences": conf_all[keep]}
        start = 0
        for stamp, cam, end in zip(stamps, cams, ends, strict=True):
            self.pub.publish(encode_roadway_columns(
                stamp, {name: v[start:end] for name, v in columns.items()}, cam))
            self.diag.latency_from(stamp)
            start = end
        self.diag.count("messages_out", len(frames))
        for reason, n in self.stats.dropped.items():
            self.diag.counts[f"dropped_{reason}"] = n

    def flush(self) -> None:
        self.inbox.drain()
        self.multi.drain()


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-roadway-projector", RoadwayProjector, argv,
                    on_shutdown=lambda n: n.flush())


if __name__ == "__main__":
    sys.exit(main())

"""``i24-roadway-projector``: every camera's image boxes -> roadway boxes.

Subscribes ``/i24/<cam>/boxes_image`` for the ``cameras`` parameter, converts each frame with
the homography valid at its stamp (kept from the latched ``/i24/homography`` topic, fallback
dynamic -> static -> reference, cached per camera-side and record), drops boxes outside the
camera-side's field of view, and publishes ``/i24/roadway/boxes``.  A camera without a valid
homography has its boxes dropped and counted; the others are unaffected.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_msgs.msg import Homography, ImageBoxes, RoadwayBoxes
from i24_msgs_py.convert import from_msg, to_msg
from i24_msgs_py.nodes.node_tools import (
    Diagnostics,
    ParameterError,
    declare,
    decode_counted,
    run_node,
)
from i24_msgs_py.topics import (
    HOMOGRAPHY_TOPIC,
    ROADWAY_BOXES_TOPIC,
    QosKind,
    boxes_topic,
    qos_profile,
)
from i24_track.projection import ProjectionStats, TimedCalibration, project_image_boxes

__all__ = ["RoadwayProjector", "main"]


class RoadwayProjector(Node):
    def __init__(self, name: str = "roadway_projector", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        folder = declare(self, "calibration", "", "calibration folder (roadway system, "
                         "fields of view)")
        cameras = declare(self, "cameras", [""], "camera ids to subscribe")
        if not folder:
            raise ParameterError(f"node {self.get_name()}: parameter 'calibration' is required")
        self.base = Calibration.load(folder)
        self.cameras = [c for c in cameras if c] or self.base.camera_ids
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
                                         qos_profile(QosKind.STREAM))
        self.create_subscription(Homography, HOMOGRAPHY_TOPIC, self.on_homography,
                                 qos_profile(QosKind.LATCHED))
        for cam in self.cameras:
            self.create_subscription(ImageBoxes, boxes_topic(cam), self.on_boxes,
                                     qos_profile(QosKind.STREAM))

    def on_homography(self, msg: Homography) -> None:
        self.store.add([from_msg(msg)])
        self.timed.changed()
        self.diag.count("homographies_in")

    def on_boxes(self, msg: ImageBoxes) -> None:
        self.diag.count("messages_in")
        boxes = decode_counted(msg, self.diag)
        if boxes is None:
            return
        cal = self.timed.at(boxes.camera_id, boxes.stamp_ns)
        if cal is None:
            self.diag.count("dropped_no_homography", len(boxes))
            return
        road = project_image_boxes(boxes, cal, self.stats)
        for reason, n in self.stats.dropped.items():
            self.diag.counts[f"dropped_{reason}"] = n
        self.pub.publish(to_msg(road))
        self.diag.count("messages_out")
        self.diag.latency_from(boxes.stamp_ns)


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-roadway-projector", RoadwayProjector, argv)


if __name__ == "__main__":
    sys.exit(main())

"""``i24-detector``: the per-camera detector node.

Subscribes ``/i24/<cam>/image/compressed`` and publishes ``/i24/<cam>/boxes_image``.
``mode: replay`` publishes, for each frame received, that frame's boxes from a detection set
(a bag's detection topic, matched by stamp; never truth).  ``mode: model`` is the torch
detector of issue 8 and is refused until it lands.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_detect.replay import DetectionSet
from i24_msgs.msg import ImageBoxes
from i24_msgs_py.convert import stamp_to_ns, to_msg
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, declare, run_node
from i24_msgs_py.topics import QosKind, boxes_topic, image_topic, qos_profile

__all__ = ["DetectorNode", "main"]

MODES = ("replay", "model")


class DetectorNode(Node):
    def __init__(self, name: str = "detector", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.camera_id = declare(self, "camera_id", "", "camera to detect in, e.g. P01C01")
        mode = declare(self, "mode", "replay", "replay a detection set or run the model",
                       choices=MODES)
        source = declare(self, "detections_bag", "", "replay: bag holding the detections")
        topic = declare(self, "detections_topic", "", "replay: topic in that bag "
                        "(default /i24/<cam>/boxes_image)")
        if not self.camera_id:
            raise ParameterError(f"node {self.get_name()}: parameter 'camera_id' is required")
        if mode == "model":
            raise ParameterError(f"node {self.get_name()}: parameter 'mode' = 'model' needs "
                                 "the neural detector (issue 8), not available yet; use replay")
        if not source:
            raise ParameterError(f"node {self.get_name()}: parameter 'detections_bag' is "
                                 "required in replay mode")
        self.detections = DetectionSet.from_bag(source, self.camera_id, topic or None)
        self.diag = Diagnostics(self)
        self.pub = self.create_publisher(ImageBoxes, boxes_topic(self.camera_id),
                                         qos_profile(QosKind.STREAM))
        self.create_subscription(CompressedImage, image_topic(self.camera_id), self.on_image,
                                 qos_profile(QosKind.STREAM))
        self.get_logger().info(f"replaying {len(self.detections.by_stamp)} frames of "
                               f"detections for {self.camera_id}")

    def on_image(self, msg: CompressedImage) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        self.diag.count("images_in")
        if stamp not in self.detections.by_stamp:
            self.diag.count("frames_without_detections")
        self.pub.publish(to_msg(self.detections.boxes_at(stamp)))
        self.diag.count("boxes_messages_out")


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-detector", DetectorNode, argv)


if __name__ == "__main__":
    sys.exit(main())

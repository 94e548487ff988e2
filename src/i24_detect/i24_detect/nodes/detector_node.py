"""``i24-detector``: the per-camera detector node.

Subscribes ``/i24/<cam>/image/compressed`` and publishes ``/i24/<cam>/boxes_image``.
``mode: replay`` publishes, for each frame received, that frame's boxes from a detection set
(a bag's detection topic, matched by stamp; never truth).  ``mode: model`` runs the two-frame
RetinaNet (``checkpoint``, default: the model shipped in ``i24_detect/models``) on CPU or
CUDA: it keeps the camera's rolling average, batches ``batch`` frames, drops boxes whose
bottom centre falls outside ``mask`` (a PNG, white = keep) and publishes ``ImageBoxes`` with
each frame's stamp.  A frame that does not decode, or whose size changed, is skipped and
counted.  Parameters: :mod:`i24_detect.detector_params` (the model's declared in model mode
only; defaults and schema in ``config/`` and ``schema/``).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_detect.detector_params import MODES, NODE_NAME, DetectorSettings, ModelSettings
from i24_detect.model_runner import ModelRunner, torch_threads
from i24_detect.replay import DetectionSet
from i24_msgs.msg import ImageBoxes
from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.convert import stamp_to_ns, to_msg
from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import QosKind, boxes_topic, image_topic, qos_profile

__all__ = ["MODES", "DetectorNode", "main"]


class DetectorNode(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = declare_settings(self, DetectorSettings)
        self.camera_id = self.settings.camera_id
        mode, source = self.settings.mode, self.settings.detections_bag
        topic = self.settings.detections_topic
        if not self.camera_id:
            raise ParameterError(f"node {self.get_name()}: parameter 'camera_id' is required")
        self.diag = Diagnostics(self)
        self.pub = self.create_publisher(ImageBoxes, boxes_topic(self.camera_id),
                                         qos_profile(QosKind.STREAM))
        if mode == "model":
            self._init_model()
            return
        if not source:
            raise ParameterError(f"node {self.get_name()}: parameter 'detections_bag' is "
                                 "required in replay mode")
        self.detections = DetectionSet.from_bag(source, self.camera_id, topic or None)
        self.create_subscription(CompressedImage, image_topic(self.camera_id), self.on_image,
                                 qos_profile(QosKind.STREAM))
        self.get_logger().info(f"replaying {len(self.detections.by_stamp)} frames of "
                               f"detections for {self.camera_id}")

    def _init_model(self) -> None:
        m = self.model_settings = declare_settings(self, ModelSettings)
        checkpoint, device = m.checkpoint, m.device
        torch_threads(m.threads)
        try:
            self.runner = ModelRunner(checkpoint, device, m.score_threshold, m.batch,
                                      m.mask or None)
        except I24Error as exc:
            raise ParameterError(f"node {self.get_name()}: {exc}") from None
        self.create_subscription(CompressedImage, image_topic(self.camera_id),
                                 self.on_image_model, qos_profile(QosKind.STREAM))
        self.get_logger().info(f"running {checkpoint} on {device} for {self.camera_id}")

    def on_image_model(self, msg: CompressedImage) -> None:
        self.diag.count("images_in")
        for frame in self.runner.add(stamp_to_ns(msg.header.stamp), bytes(msg.data)):
            self.pub.publish(to_msg(ImageBoxesArray(
                stamp_ns=frame.stamp_ns, camera_id=self.camera_id, corners=frame.corners,
                classes=frame.classes, confidences=frame.confidences)))
            self.diag.count("boxes_messages_out")
        for key, n in self.runner.counts.items():
            self.diag.counts[key] = n

    def flush(self) -> None:
        """On shutdown: frames still waiting for a full batch are detected too."""
        if hasattr(self, "runner"):
            for frame in self.runner.flush():
                self.pub.publish(to_msg(ImageBoxesArray(
                    stamp_ns=frame.stamp_ns, camera_id=self.camera_id, corners=frame.corners,
                    classes=frame.classes, confidences=frame.confidences)))

    def on_image(self, msg: CompressedImage) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        self.diag.count("images_in")
        if stamp not in self.detections.by_stamp:
            self.diag.count("frames_without_detections")
        self.pub.publish(to_msg(self.detections.boxes_at(stamp)))
        self.diag.count("boxes_messages_out")


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-detector", DetectorNode, argv, on_shutdown=DetectorNode.flush)


if __name__ == "__main__":
    sys.exit(main())

"""``i24-redactor``: redact the cameras' images before anything records or publishes them.

Per camera of ``cameras``: subscribes ``/i24/<cam>/image/compressed`` (the raw frames) and
``/i24/<cam>/boxes_image`` (the detector's boxes), and publishes
``/i24/<cam>/image/redacted`` (``sensor_msgs/CompressedImage``, JPEG): the frame with the
plates of the boxes of its stamp blacked out, and the redactions file's virtual masks and
active polygons applied (:class:`i24_redact.redactor.Redactor`).  An image waits up to
``boxes_wait_s`` for its boxes (they may come before or after it); then it is dropped
(``images_dropped_no_boxes``), or published with masks and polygons only where
``publish_without_boxes`` is set (``images_without_boxes``).  /diagnostics counts
``images_in``, ``images_out``, ``plates``, ``masks``, ``polygons_blurred``,
``polygons_filled`` and the latency from capture to publication.

Parameters: :mod:`i24_redact.redactor_params` (defaults ``config/redactor.param.yaml``).
A bad parameter or redactions file: one line on stderr, exit code 2.
"""

from __future__ import annotations

import functools
import sys
import time
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_msgs.msg import ImageBoxes
from i24_msgs_py.convert import from_msg
from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import (
    QosKind,
    boxes_topic,
    image_topic,
    qos_profile,
    redacted_image_topic,
)
from i24_redact.polygons import RedactionPlan, read_redactions
from i24_redact.redactor import Redactor
from i24_redact.redactor_params import NODE_NAME, PROG, RedactorSettings

__all__ = ["RedactorNode", "main"]

_NS = 1_000_000_000
_KEEP_BOXES = 100        # per camera: the boxes of this many recent stamps wait for images
_SWEEP_S = 0.05          # how often waiting images are checked against boxes_wait_s


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * _NS + int(msg.header.stamp.nanosec)


class _Camera:
    """One camera's images and boxes waiting for each other, by stamp."""

    def __init__(self) -> None:
        self.images: OrderedDict[int, tuple[float, CompressedImage]] = OrderedDict()
        self.boxes: OrderedDict[int, tuple[np.ndarray, np.ndarray]] = OrderedDict()

    def add_boxes(self, stamp: int, corners: np.ndarray, classes: np.ndarray) -> None:
        self.boxes[stamp] = (corners, classes)
        while len(self.boxes) > _KEEP_BOXES:
            self.boxes.popitem(last=False)


class RedactorNode(Node):
    """Redacts every camera of ``cameras``; publishes the redacted images."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = s = declare_settings(self, RedactorSettings)
        if not s.cameras:
            raise ParameterError(f"node {self.get_name()}: parameter 'cameras' is required")
        plan = read_redactions(s.redactions) if s.redactions else RedactionPlan()
        self.redactor = Redactor(s.redactor_config(), plan)
        self.diag = Diagnostics(self)
        self.cams = {cam: _Camera() for cam in s.cameras}
        qos = qos_profile(QosKind.STREAM)
        self.pubs = {cam: self.create_publisher(CompressedImage, redacted_image_topic(cam),
                                                qos) for cam in s.cameras}
        for cam in s.cameras:
            self.create_subscription(CompressedImage, image_topic(cam),
                                     functools.partial(self.on_image, cam), qos)
            self.create_subscription(ImageBoxes, boxes_topic(cam),
                                     functools.partial(self.on_boxes, cam), qos)
        self.create_timer(_SWEEP_S, self.sweep)
        self.get_logger().info(f"redacting {len(s.cameras)} cameras ("
                               f"{sum(len(plan.for_camera(c).masks) for c in s.cameras)} "
                               "virtual masks)")

    def on_image(self, cam: str, msg: CompressedImage) -> None:
        self.diag.count("images_in")
        stamp = _stamp_ns(msg)
        mine = self.cams[cam]
        if stamp in mine.boxes:
            self._publish(cam, stamp, msg, mine.boxes.pop(stamp))
        else:
            mine.images[stamp] = (time.monotonic(), msg)

    def on_boxes(self, cam: str, msg: ImageBoxes) -> None:
        try:
            boxes = from_msg(msg)
        except I24Error:
            self.diag.count("malformed_boxes")
            return
        mine = self.cams[cam]
        waiting = mine.images.pop(boxes.stamp_ns, None)
        if waiting is not None:
            self._publish(cam, boxes.stamp_ns, waiting[1], (boxes.corners, boxes.classes))
        else:
            mine.add_boxes(boxes.stamp_ns, boxes.corners, boxes.classes)

    def sweep(self) -> None:
        """Images whose boxes did not come within ``boxes_wait_s``: drop or publish."""
        limit = time.monotonic() - self.settings.boxes_wait_s
        for cam, mine in self.cams.items():
            while mine.images and next(iter(mine.images.values()))[0] < limit:
                stamp, (_, msg) = mine.images.popitem(last=False)
                if self.settings.publish_without_boxes:
                    self.diag.count("images_without_boxes")
                    self._publish(cam, stamp, msg, None)
                else:
                    self.diag.count("images_dropped_no_boxes")

    def _publish(self, cam: str, stamp: int, msg: CompressedImage,
                 boxes: tuple[np.ndarray, np.ndarray] | None) -> None:
        corners, classes = boxes if boxes is not None else (None, None)
        try:
            data, done = self.redactor.redact_jpeg(cam, stamp, bytes(msg.data), corners,
                                                   classes)
        except I24Error as exc:
            self.diag.count("images_unreadable")
            self.get_logger().warning(str(exc))
            return
        out = CompressedImage(header=msg.header, format="jpeg")
        out.data = data
        self.pubs[cam].publish(out)
        for key, n in done.counts().items():
            self.diag.count(key, n)
        self.diag.count("images_out")
        self.diag.latency_from(stamp)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-redactor``."""
    return run_node(PROG, RedactorNode, argv)


if __name__ == "__main__":
    sys.exit(main())

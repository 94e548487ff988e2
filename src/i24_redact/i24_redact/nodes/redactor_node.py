"""``i24-redactor``: redact the cameras' images before anything records or publishes them.

Per camera of ``cameras``: subscribes ``/i24/<cam>/image/compressed`` (the raw frames) and
``/i24/<cam>/boxes_image`` (the detector's boxes), and publishes
``/i24/<cam>/image/redacted`` (``sensor_msgs/CompressedImage``, JPEG): the frame with the
plates of the boxes of its stamp blacked out, and the redactions file's virtual masks and
active polygons applied (:class:`i24_redact.redactor.Redactor`).  An image goes out once
the boxes of its stamp and (``bridge``) of the camera's next ``lookahead_frames`` frames
are in: a vehicle the detector missed in this frame (or in a few around it) but found in
the frames around is covered too, and a vehicle of the two frames before that this one
lacks gets its extrapolated box (:mod:`i24_redact.bridging`; ``lookahead_frames`` frames of
latency, 1 by default).  An image waits
up to ``boxes_wait_s``; then it goes out with what there is, or, where its own boxes never
came, is dropped
(``images_dropped_no_boxes``; ``publish_without_boxes``: out with masks and polygons only).
/diagnostics counts ``images_in``, ``images_out``, ``plates``, ``boxes_bridged``,
``masks``, ``polygons_blurred``, ``polygons_filled`` and the latency from capture to
publication.

Parameters: :mod:`i24_redact.redactor_params` (defaults ``config/redactor.param.yaml``).
A bad parameter or redactions file: one line on stderr, exit code 2.
"""

from __future__ import annotations

import functools
import sys
import time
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
from i24_redact.bridging import Boxes, with_bridged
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
    """One camera's images waiting for boxes, and its recent boxes, by stamp.

    An image goes out once the boxes of its own stamp and of a later one are in (the later
    frame's boxes bridge a vehicle the detector missed in this one), in stamp order.
    """

    def __init__(self) -> None:
        self.images: dict[int, tuple[float, CompressedImage]] = {}
        self.boxes: dict[int, Boxes] = {}

    def add_boxes(self, stamp: int, boxes: Boxes) -> None:
        self.boxes[stamp] = boxes
        for old in sorted(self.boxes)[:-_KEEP_BOXES]:
            del self.boxes[old]

    def neighbours(self, stamp: int, n: int) -> tuple[list[Boxes], list[Boxes]]:
        """The boxes of up to ``n`` stamps before and after ``stamp``, nearest first."""
        before = sorted((s for s in self.boxes if s < stamp), reverse=True)[:n]
        after = sorted(s for s in self.boxes if s > stamp)[:n]
        return [self.boxes[s] for s in before], [self.boxes[s] for s in after]

    def ready(self, lookahead: int) -> list[int]:
        """The waiting stamps that can go out now: their boxes and those of ``lookahead``
        later stamps are in.  Oldest first, stopping at one that cannot (the output stays
        in stamp order)."""
        stamps = np.array(sorted(self.boxes), np.int64)
        out = []
        for stamp in sorted(self.images):
            later = len(stamps) - int(np.searchsorted(stamps, stamp, side="right"))
            if stamp not in self.boxes or later < lookahead:
                break
            out.append(stamp)
        return out


class RedactorNode(Node):
    """Redacts every camera of ``cameras``; publishes the redacted images."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = s = declare_settings(self, RedactorSettings)
        if not s.cameras:
            raise ParameterError(f"node {self.get_name()}: parameter 'cameras' is required")
        plan = read_redactions(s.redactions) if s.redactions else RedactionPlan()
        self.redactor = Redactor(s.redactor_config(), plan)
        self.bridge = s.bridge_config()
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
        self.cams[cam].images[_stamp_ns(msg)] = (time.monotonic(), msg)
        self._release(cam)

    def on_boxes(self, cam: str, msg: ImageBoxes) -> None:
        try:
            boxes = from_msg(msg)
        except I24Error:
            self.diag.count("malformed_boxes")
            return
        self.cams[cam].add_boxes(boxes.stamp_ns, (boxes.corners, boxes.classes))
        self._release(cam)

    def _release(self, cam: str) -> None:
        mine = self.cams[cam]
        for stamp in mine.ready(self.bridge.lookahead_frames if self.bridge else 0):
            self._publish(cam, stamp)

    def sweep(self) -> None:
        """Images that waited ``boxes_wait_s``: out with what there is, or dropped where
        their own boxes never came (unless ``publish_without_boxes``)."""
        limit = time.monotonic() - self.settings.boxes_wait_s
        for cam, mine in self.cams.items():
            for stamp in sorted(mine.images):
                if mine.images[stamp][0] >= limit:
                    break
                if stamp in mine.boxes or self.settings.publish_without_boxes:
                    self._publish(cam, stamp)
                else:
                    del mine.images[stamp]
                    self.diag.count("images_dropped_no_boxes")

    def _publish(self, cam: str, stamp: int) -> None:
        mine = self.cams[cam]
        _, msg = mine.images.pop(stamp)
        now = mine.boxes.get(stamp)
        if now is None:
            self.diag.count("images_without_boxes")
        bridged = 0
        if self.bridge is not None:
            before, after = mine.neighbours(stamp, self.bridge.max_missed)
            now, bridged = with_bridged(before, now, after, self.bridge)
        corners, classes = now if now is not None else (None, None)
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
        self.diag.count("boxes_bridged", bridged)
        self.diag.count("images_out")
        self.diag.latency_from(stamp)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-redactor``."""
    return run_node(PROG, RedactorNode, argv)


if __name__ == "__main__":
    sys.exit(main())

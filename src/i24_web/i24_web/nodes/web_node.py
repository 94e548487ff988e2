"""``i24-web``: the running graph in a browser, at http://127.0.0.1:8024/ by default.

Subscribes ``/i24/tracks`` (raw, decoded without message objects), ``/diagnostics`` and the
latched ``/i24/homography``, keeps what the page shows in a
:class:`~i24_web.live_state.LiveState`, and serves it (:class:`~i24_web.server.LiveServer`:
the page's files over HTTP, the data over a WebSocket at ``rate_hz``).  The page: the road in
roadway coordinates with every track's footprint (pan with the mouse, zoom with the wheel,
the id on hover), the time-space diagram of each direction, the camera view (``camera``:
its newest frame, its detector's boxes of that frame, the tracks projected back through the
homography in force, with ``calibration``), and the health of every node (its
``/diagnostics``) and the homography source of every camera-side.  It loads nothing from
elsewhere.

Parameters: :mod:`i24_web.web_params` (defaults and schema in ``config/`` and ``schema/``).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_calib.calibration import Calibration
from i24_msgs.msg import Homography, ImageBoxes, Tracks
from i24_msgs_py.cdr import decode_tracks
from i24_msgs_py.convert import stamp_to_ns
from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.inbox import RawInbox
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, decode_counted, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    HOMOGRAPHY_TOPIC,
    TRACKS_TOPIC,
    QosKind,
    boxes_topic,
    image_topic,
    qos_profile,
)
from i24_web.camera_view import CameraView
from i24_web.live_state import LiveState
from i24_web.server import LiveServer
from i24_web.web_params import NODE_NAME, WebSettings

__all__ = ["WebNode", "main"]


class WebNode(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        s = declare_settings(self, WebSettings)
        self.state = LiveState(history_s=s.history_s, history_every_s=s.history_every_s,
                               camera=self._camera_view(s),
                               camera_every=max(1, round(s.rate_hz / s.camera_rate_hz)))
        self.diag = Diagnostics(self)
        self.inbox = RawInbox(self, Tracks, [TRACKS_TOPIC], qos_profile(QosKind.STREAM),
                              self.on_tracks, 0.02, 1000)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diagnostics, 50)
        self.create_subscription(Homography, HOMOGRAPHY_TOPIC, self.on_homography,
                                 qos_profile(QosKind.LATCHED))
        if s.camera:
            self.create_subscription(CompressedImage, image_topic(s.camera), self.on_image,
                                     qos_profile(QosKind.SENSOR))
            self.create_subscription(ImageBoxes, boxes_topic(s.camera), self.on_boxes,
                                     qos_profile(QosKind.STREAM))
        try:
            self.server = LiveServer(self.state, s.host, s.port, s.rate_hz,
                                     s.nice).start()
        except I24Error as exc:
            raise ParameterError(f"node {self.get_name()}: {exc}") from None
        self.get_logger().info(f"serving http://{s.host}:{self.server.port}/")
        self.create_timer(1.0, self.on_timer)

    def _camera_view(self, s: WebSettings) -> CameraView | None:
        if not s.camera:
            return None
        try:
            cal = Calibration.load(s.calibration) if s.calibration else None
            image_topic(s.camera)
        except I24Error as exc:
            raise ParameterError(f"node {self.get_name()}: {exc}") from None
        return CameraView(s.camera, cal)

    def on_image(self, msg: CompressedImage) -> None:
        assert self.state.camera is not None
        self.state.camera.add_image(stamp_to_ns(msg.header.stamp), bytes(msg.data))

    def on_boxes(self, msg: ImageBoxes) -> None:
        boxes = decode_counted(msg, self.diag)
        if boxes is not None and self.state.camera is not None:
            self.state.camera.add_boxes(boxes)

    def on_tracks(self, batch: list[tuple[int, bytes]]) -> None:
        """Each message updates the state; the page gets the newest at its own rate."""
        self.diag.count("messages_in", len(batch))
        for _, data in batch:
            tracks = decode_counted(data, self.diag, decode_tracks)
            if tracks is not None:
                self.state.add_tracks(tracks)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.state.add_diagnostics(status.name, {kv.key: kv.value for kv in status.values})

    def on_homography(self, msg: Homography) -> None:
        side = f"{msg.camera_id}_{'EB' if msg.direction > 0 else 'WB'}"
        self.state.add_homography(side, int(msg.source))
        if self.state.camera is not None and msg.camera_id == self.state.camera.camera:
            record = decode_counted(msg, self.diag)
            if record is not None:
                self.state.camera.set_homography(record)

    def on_timer(self) -> None:
        self.diag.counts["clients"] = len(self.server.clients)
        self.diag.counts["frames_sent"] = self.server.frames_sent

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-web", WebNode, argv)


if __name__ == "__main__":
    sys.exit(main())

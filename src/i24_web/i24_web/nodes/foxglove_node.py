"""``i24-foxglove``: the running graph over the Foxglove WebSocket protocol.

Serves (``foxglove-sdk``; ws://127.0.0.1:8765 by default) ``/i24/tracks`` as
``foxglove.SceneUpdate`` (a cube per track in the ``roadway`` frame,
:func:`~i24_web.scene.track_scene`), each camera of ``cameras`` as
``foxglove.CompressedImage`` on ``/i24/<cam>/image/compressed``, and ``/diagnostics`` as
JSON.  Tracks and images go out at most ``rate_hz`` times a second per topic (the newest
message), each with its stamp as log time.  Open it in Foxglove (Open connection ->
Foxglove WebSocket) with the layout ``i24_web/foxglove/i24-live.json``.

Parameters: :mod:`i24_web.foxglove_params` (defaults and schema in ``config/`` and
``schema/``).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import foxglove
from diagnostic_msgs.msg import DiagnosticArray
from foxglove.channels import CompressedImageChannel, SceneUpdateChannel
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_msgs.msg import Tracks
from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.cdr import decode_tracks
from i24_msgs_py.convert import stamp_to_ns
from i24_msgs_py.nodes.inbox import RawInbox
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, decode_counted, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import DIAGNOSTICS_TOPIC, TRACKS_TOPIC, QosKind, image_topic, qos_profile
from i24_web.foxglove_params import NODE_NAME, FoxgloveSettings
from i24_web.scene import image_message, track_scene

__all__ = ["DIAGNOSTICS_SCHEMA", "FoxgloveBridge", "main"]

#: the JSON schema of the diagnostics channel: one node's status
DIAGNOSTICS_SCHEMA = {"type": "object", "properties": {
    "node": {"type": "string"}, "level": {"type": "integer"}, "message": {"type": "string"},
    "values": {"type": "object", "additionalProperties": {"type": "string"}}}}


class FoxgloveBridge(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        s = declare_settings(self, FoxgloveSettings)
        self.diag = Diagnostics(self)
        try:
            self.server = foxglove.start_server(name="i24", host=s.host, port=s.port)
        except Exception as exc:      # the SDK's own error types: a port in use, say
            raise ParameterError(f"node {self.get_name()}: cannot serve Foxglove on "
                                 f"{s.host}:{s.port} ({exc})") from None
        self.scene = SceneUpdateChannel(TRACKS_TOPIC)
        self.images = {c: CompressedImageChannel(image_topic(c)) for c in s.cameras}
        self.status = foxglove.Channel(DIAGNOSTICS_TOPIC, schema=DIAGNOSTICS_SCHEMA,
                                       message_encoding="json")
        self.newest_tracks: TracksArray | None = None
        self.newest_images: dict[str, tuple[int, bytes, str]] = {}
        RawInbox(self, Tracks, [TRACKS_TOPIC], qos_profile(QosKind.STREAM), self.on_tracks,
                 0.02, 1000)
        for cam in s.cameras:
            self.create_subscription(CompressedImage, image_topic(cam), self._receiver(cam),
                                     qos_profile(QosKind.SENSOR))
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diagnostics, 50)
        self.create_timer(1.0 / s.rate_hz, self.send)
        self.get_logger().info(f"serving Foxglove on ws://{s.host}:{self.server.port}")

    def _receiver(self, camera: str) -> Any:
        def receive(msg: CompressedImage) -> None:
            self.on_image(camera, msg)
        return receive

    def on_tracks(self, batch: list[tuple[int, bytes]]) -> None:
        self.diag.count("messages_in", len(batch))
        for _, data in batch:
            tracks = decode_counted(data, self.diag, decode_tracks)
            if tracks is not None:
                self.newest_tracks = tracks

    def on_image(self, camera: str, msg: CompressedImage) -> None:
        self.newest_images[camera] = (stamp_to_ns(msg.header.stamp), bytes(msg.data),
                                      msg.format or "jpeg")

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        for s in msg.status:
            self.status.log({"node": s.name, "level": int.from_bytes(s.level, "little")
                             if isinstance(s.level, bytes) else int(s.level),
                             "message": s.message,
                             "values": {kv.key: kv.value for kv in s.values}}, log_time=stamp)

    def send(self) -> None:
        """The newest tracks and images, each once."""
        if self.newest_tracks is not None:
            t, self.newest_tracks = self.newest_tracks, None
            self.scene.log(track_scene(t), log_time=int(t.stamp_ns))
            self.diag.count("scenes_sent")
        for cam, (stamp, data, fmt) in self.newest_images.items():
            self.images[cam].log(image_message(stamp, cam, data, fmt), log_time=stamp)
            self.diag.count("images_sent")
        self.newest_images.clear()

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-foxglove", FoxgloveBridge, argv)


if __name__ == "__main__":
    sys.exit(main())

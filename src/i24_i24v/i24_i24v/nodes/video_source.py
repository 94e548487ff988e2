"""``i24-video-source``: the camera source for an I24V release's real video.

Publishes every frame of the release's ``video/PXXCXX_<ns>.mkv`` files as
``sensor_msgs/CompressedImage`` (``format`` "jpeg") on ``/i24/<cam>/image/compressed``:
``header.stamp`` is the frame's stamp from its container (the file name's offset plus the
frame's millisecond pts, :mod:`i24_i24v.video`), ``header.frame_id`` the camera id.  All
cameras go out merged in stamp order, timed by their stamps (scaled by ``rate``; 0 = as fast
as possible), so the graph runs on the release's video as it does on a bag
(``i24-play --video DIR`` does the same from the command line).  The node exits by itself
when every file is done, once reliable subscribers have acknowledged every frame.

Parameters (:mod:`i24_i24v.video_source_params`, defaults and schema in ``config/`` and
``schema/``): ``video_dir`` (required), ``cameras`` (empty = every file's camera), ``rate``,
``jpeg_quality``, ``wait_for_subscribers_s`` (before the first frame, wait until every
camera's topic has a subscriber), ``redactions`` (a redactions file: its virtual masks are
filled black in every frame before it is encoded, so no pixel of them reaches a topic;
seed App. 8), ``best_effort``.  The images are published reliable
(QoS ``stream``) by default, as ``i24-play`` does, because the detector and the homography
estimator subscribe reliable and a best-effort publisher would never match them;
``best_effort:=true`` publishes with QoS ``sensor`` for best-effort subscribers.
/diagnostics counts ``frames_out`` and ``frames_late`` (out more than 0.1 s after their
time: decoding does not keep up with ``rate``).  A bad parameter or file, at start or while
playing: one line on stderr, exit code 2.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_i24v.video import VideoError
from i24_i24v.video_source_params import NODE_NAME, PROG, VideoSourceSettings
from i24_msgs_py.cli import EXIT_USER_ERROR
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, run_node
from i24_msgs_py.nodes.play import VideoFolder
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import QosKind, qos_profile
from i24_redact.polygons import read_redactions
from i24_redact.redactor import Redactor

__all__ = ["VideoSource", "main"]

_TICK_S = 0.005     # timer period: a frame goes out at most this late (plus decoding)
_BUDGET_S = 0.1     # longest a tick publishes before it lets the executor run
_LATE_S = 0.1       # a frame published this much after its time counts as late
_ACK_TIMEOUT_S = 10.0


class VideoSource(Node):
    """Publishes a release ``video/`` folder's frames with their container timing."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = s = declare_settings(self, VideoSourceSettings)
        video_dir, self.rate, self.wait_s = s.video_dir, s.rate, s.wait_for_subscribers_s
        if not video_dir:
            raise ParameterError(f"node {self.get_name()}: parameter 'video_dir' is required")
        masks = (Redactor(plan=read_redactions(s.redactions)).mask if s.redactions
                 else None)
        folder = VideoFolder(video_dir, list(s.cameras) or None, s.jpeg_quality, masks)
        qos = qos_profile(QosKind.SENSOR if s.best_effort else QosKind.STREAM)
        self.pubs = {topic: self.create_publisher(CompressedImage, topic, qos)
                     for topic in folder.topics()}
        self.diag = Diagnostics(self)
        self._messages = folder.messages()
        self._next = next(self._messages, None)  # opens every file: a bad one fails here
        self._wait_until = time.monotonic() + self.wait_s
        self._t0: tuple[float, int] | None = None  # (wall s, stamp ns) of the first frame
        self.finished = False
        self.failed: str | None = None
        self.create_timer(_TICK_S, self._tick)
        self.get_logger().info(f"playing {len(self.pubs)} cameras from {video_dir} at rate "
                               f"{self.rate:g}")

    def _tick(self) -> None:
        if self.finished or (self._t0 is None and not self._subscribed()):
            return
        try:
            self._publish_due()
        except VideoError as exc:
            self.failed, self.finished = str(exc), True

    def _subscribed(self) -> bool:
        """Whether to start: every topic is subscribed, or the wait is over."""
        if all(pub.get_subscription_count() > 0 for pub in self.pubs.values()):
            return True
        if time.monotonic() < self._wait_until:
            return False
        if self.wait_s > 0:
            self.get_logger().warning(f"not every topic has a subscriber after {self.wait_s:g}"
                                      " s; playing anyway")
        return True

    def _publish_due(self) -> None:
        """Publish the frames whose time has come (at most ``_BUDGET_S`` of work)."""
        end = time.monotonic() + _BUDGET_S
        while self._next is not None:
            now = time.monotonic()
            if now >= end:
                return
            if self._t0 is None:
                self._t0 = (now, self._next.log_time_ns)
            due = self._due(self._next.log_time_ns)
            if now < due:
                return
            if now - due > _LATE_S:
                self.diag.count("frames_late")
            self.pubs[self._next.topic].publish(self._next.data)
            self.diag.count("frames_out")
            self._next = next(self._messages, None)
        self.finished = True
        self.get_logger().info(f"published {self.diag.counts.get('frames_out', 0)} frames")

    def _due(self, stamp_ns: int) -> float:
        """The monotonic time (s) at which a frame of this stamp goes out."""
        wall0, stamp0 = self._t0  # type: ignore[misc]
        return wall0 + (stamp_ns - stamp0) / 1e9 / self.rate if self.rate > 0 else wall0

    def drain(self) -> None:
        """On shutdown: wait for reliable subscribers' acknowledgements, close the files."""
        for pub in self.pubs.values():
            pub.wait_for_all_acked(Duration(seconds=_ACK_TIMEOUT_S))
        self._messages.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-video-source``: 0 when every file played, 2 on a bad one."""
    made: list[VideoSource] = []

    def factory() -> VideoSource:
        made.append(VideoSource())
        return made[0]

    code = run_node(PROG, factory, argv, on_shutdown=VideoSource.drain,
                    done=lambda node: node.finished)
    if made and made[0].failed:
        print(f"{PROG}: error: {made[0].failed}", file=sys.stderr)
        return EXIT_USER_ERROR
    return code


if __name__ == "__main__":
    sys.exit(main())

"""``i24-tracker``: fuses every camera's roadway boxes into tracks.

Subscribes ``/i24/roadway/boxes`` raw, in batches (every ``batch_period_s`` or at
``batch_max_messages``; :class:`~i24_msgs_py.nodes.inbox.RawInbox`, decoded without message
objects), reorders by stamp within ``latency_window_s`` (messages
later than that are dropped and counted), steps the chosen tracker once per stamp (or per
``step_s`` interval, every box at its own stamp: unsynchronized cameras) with all
cameras' boxes, and publishes ``/i24/tracks`` and ``/i24/tracks/markers``
(visualization_msgs/MarkerArray, one cube per track, for RViz and Foxglove).  When no box
has arrived for a window's worth of wall time, what is pending is released.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from i24_msgs.msg import RoadwayBoxes, Tracks
from i24_msgs_py.cdr import decode_roadway_boxes, encode_tracks
from i24_msgs_py.errors import FieldError
from i24_msgs_py.markers import encode_track_markers
from i24_msgs_py.nodes.inbox import RawInbox
from i24_msgs_py.nodes.node_tools import Diagnostics, declare, run_node
from i24_msgs_py.topics import (
    ROADWAY_BOXES_TOPIC,
    TRACK_MARKERS_TOPIC,
    TRACKS_TOPIC,
    QosKind,
    qos_profile,
)
from i24_track.reorder import ReorderBuffer
from i24_track.step import Step
from i24_track.trackers import TRACKER_NAMES, make_tracker

__all__ = ["TrackerNode", "main"]

STREAMING_TRACKERS = tuple(n for n in TRACKER_NAMES if n != "oracle")


class TrackerNode(Node):
    def __init__(self, name: str = "tracker", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        tracker = declare(self, "tracker", "bytetrack_l2", "tracker to run",
                          choices=STREAMING_TRACKERS)
        window = declare(self, "latency_window_s", 0.5, "longest wait for a late camera (s)",
                         (0.0, 10.0))
        self.markers_every = declare(self, "markers_every", 5, "publish markers every n-th "
                                     "step (0 = never)", (0, 1000))
        keep = declare(self, "keep_trajectories", False, "also keep every track's states in "
                       "memory (grows with the run; the published tracks need none of it)")
        self.tracker = make_tracker(tracker, record=keep)
        expected = declare(self, "expected_cameras", 0, "messages per stamp to wait for "
                           "(0 = learn from the stream)", (0, 10_000))
        step_s = declare(self, "step_s", 0.0, "tracker step: 0 = one step per stamp "
                         "(synchronized cameras), else the boxes of each interval, each box "
                         "compared at its own stamp", (0.0, 1.0))
        self.buffer = ReorderBuffer(int(window * 1e9), expected, int(round(step_s * 1e9)))
        self.window_s = window
        self.last_arrival = time.monotonic()
        self.diag = Diagnostics(self)
        self.pub = self.create_publisher(Tracks, TRACKS_TOPIC, qos_profile(QosKind.STREAM))
        self.markers = self.create_publisher(MarkerArray, TRACK_MARKERS_TOPIC, 10)
        period = declare(self, "batch_period_s", 0.02, "longest wait of a message for its "
                         "batch (s)", (0.001, 1.0))
        most = declare(self, "batch_max_messages", 1000, "a batch this large is taken at "
                       "once", (1, 100_000))
        self.inbox = RawInbox(self, RoadwayBoxes, [ROADWAY_BOXES_TOPIC],
                              qos_profile(QosKind.FAN_IN), self.on_batch, period, most)
        self.create_timer(0.05, self.on_idle)

    def on_batch(self, batch: list[tuple[int, bytes]]) -> None:
        """Each message into the reorder buffer (a loop per message, bounded by the
        batch), the steps it releases through the tracker."""
        self.last_arrival = time.monotonic()
        self.diag.count("messages_in", len(batch))
        for _, data in batch:
            try:
                boxes = decode_roadway_boxes(data)
            except FieldError as exc:
                self.diag.count("malformed")
                self.get_logger().warning(f"dropped a malformed message: {exc}")
                continue
            late_before = self.buffer.late
            self.step(self.buffer.push(boxes))
            if self.buffer.late > late_before:
                self.diag.count("boxes_dropped_late", len(boxes))
        self.diag.counts["dropped_late"] = self.buffer.late

    def on_idle(self) -> None:
        if self.buffer.pending and time.monotonic() - self.last_arrival > self.window_s:
            self.step(self.buffer.flush())

    def step(self, steps: list[Step]) -> None:
        for frame in steps:
            tracks = self.tracker.update(frame)
            self.pub.publish(encode_tracks(tracks))
            self.diag.count("steps")
            if self.markers_every and self.diag.counts["steps"] % self.markers_every == 0:
                self.markers.publish(encode_track_markers(tracks))
            self.diag.latency_from(frame.stamp_ns)
        for reason, n in self.tracker.dropped.items():
            self.diag.counts[f"dropped_{reason}"] = n

    def flush(self) -> None:
        self.inbox.drain()
        self.step(self.buffer.flush())


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-tracker", TrackerNode, argv, on_shutdown=lambda n: n.flush())


if __name__ == "__main__":
    sys.exit(main())

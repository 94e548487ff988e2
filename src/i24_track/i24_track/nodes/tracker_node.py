"""``i24-tracker``: fuses every camera's roadway boxes into tracks.

Subscribes ``/i24/roadway/boxes`` raw, in batches (every ``batch_period_s`` or at
``batch_max_messages``; :class:`~i24_msgs_py.nodes.inbox.RawInbox`, decoded without message
objects), reorders by stamp within ``latency_window_s`` (messages
later than that are dropped and counted), steps the chosen tracker once per stamp (or per
``step_s`` interval, every box at its own stamp: unsynchronized cameras) with all
cameras' boxes, and publishes ``/i24/tracks`` and ``/i24/tracks/markers``
(visualization_msgs/MarkerArray, one cube per track, for RViz and Foxglove).  When no box
has arrived for a window's worth of wall time, what is pending is released.  A stamp
released by the window without every camera's message counts ``steps_incomplete`` (a
camera's gap: late, lost, or a link down), the late messages ``dropped_late``.

With ``shard`` set (:mod:`i24_track.shards`) it tracks only that shard's boxes, with ids
from the shard's block, and publishes ``/i24/tracks/shards/<name>`` (no markers) for
``i24-track-merger``.

Parameters (:mod:`i24_track.tracker_params`, defaults and schema in ``config/`` and
``schema/``): the node's own, and every field of the tracker's config as ``config.<field>``
(``config.max_age_s:=3.0``), defaulting to the ``tracker`` preset's values.
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
import time
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from i24_msgs.msg import RoadwayBoxes, Tracks
from i24_msgs_py.cdr import decode_roadway_boxes, encode_tracks
from i24_msgs_py.markers import encode_track_markers
from i24_msgs_py.nodes.inbox import RawInbox
from i24_msgs_py.nodes.node_tools import Diagnostics, decode_counted, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import (
    ROADWAY_BOXES_TOPIC,
    TRACK_MARKERS_TOPIC,
    TRACKS_TOPIC,
    QosKind,
    qos_profile,
    shard_tracks_topic,
)
from i24_track.reorder import ReorderBuffer
from i24_track.shards import parse_shard
from i24_track.step import Step
from i24_track.tracker_params import CONFIG_PREFIX, NODE_NAME, TrackerNodeSettings
from i24_track.trackers import TrackerConfig, make_tracker, tracker_config

__all__ = ["TrackerNode", "main"]


class TrackerNode(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        node = declare_settings(self, TrackerNodeSettings)
        config = declare_settings(self, TrackerConfig, tracker_config(node.tracker),
                                  prefix=CONFIG_PREFIX, skip=("name",))
        self.settings = node
        self.shard = parse_shard(node.shard) if node.shard else None
        self.markers_every = 0 if self.shard else node.markers_every
        fields = {k: v for k, v in dataclasses.asdict(config).items() if k != "name"}
        ids = itertools.count(self.shard.id_start) if self.shard else None
        self.tracker = make_tracker(node.tracker, record=node.keep_trajectories, ids=ids,
                                    **fields)
        window = node.latency_window_s
        self.buffer = ReorderBuffer(int(window * 1e9), node.expected_cameras,
                                    int(round(node.step_s * 1e9)))
        self.window_s = window
        self.last_arrival = time.monotonic()
        self.diag = Diagnostics(self)
        topic = shard_tracks_topic(self.shard.name) if self.shard else TRACKS_TOPIC
        self.pub = self.create_publisher(Tracks, topic, qos_profile(QosKind.STREAM))
        self.markers = self.create_publisher(MarkerArray, TRACK_MARKERS_TOPIC, 10)
        self.inbox = RawInbox(self, RoadwayBoxes, [ROADWAY_BOXES_TOPIC],
                              qos_profile(QosKind.FAN_IN), self.on_batch,
                              node.batch_period_s, node.batch_max_messages)
        self.create_timer(0.05, self.on_idle)

    def on_batch(self, batch: list[tuple[int, bytes]]) -> None:
        """Each message into the reorder buffer (a loop per message, bounded by the
        batch), the steps it releases through the tracker."""
        self.last_arrival = time.monotonic()
        self.diag.count("messages_in", len(batch))
        for _, data in batch:
            boxes = decode_counted(data, self.diag, decode_roadway_boxes)
            if boxes is None:
                continue
            late_before = self.buffer.late
            self.step(self.buffer.push(boxes))
            if self.buffer.late > late_before:
                self.diag.count("boxes_dropped_late", len(boxes))
        self.diag.counts["dropped_late"] = self.buffer.late
        self.diag.counts["steps_incomplete"] = self.buffer.incomplete

    def on_idle(self) -> None:
        if self.buffer.pending and time.monotonic() - self.last_arrival > self.window_s:
            self.step(self.buffer.flush())

    def step(self, steps: list[Step]) -> None:
        for frame in steps:
            if self.shard is not None:
                frame = frame.select(self.shard.tracks_boxes(frame.boxes))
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

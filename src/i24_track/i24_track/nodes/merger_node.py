"""``i24-track-merger``: joins the tracker shards' tracks into one ``/i24/tracks``.

Subscribes ``/i24/tracks/shards/<name>`` of every shard in ``shards`` (raw, decoded without
message objects), gathers each stamp's tracks of all shards, and steps the
:class:`~i24_track.shard_merge.ShardMerger` once per stamp, in stamp order: a vehicle
crossing a seam keeps one id.  A stamp is merged as soon as every shard's tracks of it are
in, or once ``latency_window_s`` of wall time has passed since its first shard's came
(counted ``steps_incomplete``); a shard's tracks of a stamp already merged are dropped and
counted ``dropped_late``.  Publishes ``/i24/tracks`` and ``/i24/tracks/markers``;
``/diagnostics`` also counts the hand-offs (``links``), ``conflicts`` and ``duplicates``.

Parameters (:mod:`i24_track.merger_params`, defaults and schema in ``config/`` and
``schema/``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from i24_msgs.msg import Tracks
from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.cdr import decode_tracks, encode_tracks
from i24_msgs_py.errors import I24Error
from i24_msgs_py.markers import encode_track_markers
from i24_msgs_py.nodes.inbox import RawInbox
from i24_msgs_py.nodes.node_tools import (
    Diagnostics,
    ParameterError,
    decode_counted,
    run_node,
)
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import (
    TRACK_MARKERS_TOPIC,
    TRACKS_TOPIC,
    QosKind,
    qos_profile,
    shard_tracks_topic,
)
from i24_track.merger_params import NODE_NAME, MergerNodeSettings
from i24_track.shard_merge import MergeConfig, ShardMerger

__all__ = ["TrackMergerNode", "main"]

_BATCH_PERIOD_S = 0.02
_BATCH_MAX = 1000


class TrackMergerNode(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = declare_settings(self, MergerNodeSettings)
        merge = declare_settings(self, MergeConfig)
        try:
            shards = self.settings.shard_list()
        except I24Error as exc:
            raise ParameterError(f"node {self.get_name()}: {exc}") from None
        self.merger = ShardMerger(shards, merge)
        self.names = [s.name for s in shards]
        self.pending: dict[int, dict[str, TracksArray]] = {}
        self.first_seen: dict[int, float] = {}
        self.merged_up_to: int | None = None
        self.diag = Diagnostics(self)
        self.pub = self.create_publisher(Tracks, TRACKS_TOPIC, qos_profile(QosKind.STREAM))
        self.markers = self.create_publisher(MarkerArray, TRACK_MARKERS_TOPIC, 10)
        topics = [shard_tracks_topic(n) for n in self.names]
        self.inboxes = [RawInbox(self, Tracks, [t], qos_profile(QosKind.STREAM),
                                 self._receiver(n), _BATCH_PERIOD_S, _BATCH_MAX)
                        for t, n in zip(topics, self.names, strict=True)]
        self.create_timer(0.05, self.on_timer)

    def _receiver(self, shard: str) -> Any:
        def receive(batch: list[tuple[int, bytes]]) -> None:
            self.on_batch(shard, batch)
        return receive

    def on_batch(self, shard: str, batch: list[tuple[int, bytes]]) -> None:
        self.diag.count("messages_in", len(batch))
        for _, data in batch:
            tracks = decode_counted(data, self.diag, decode_tracks)
            if tracks is None:
                continue
            stamp = int(tracks.stamp_ns)
            if self.merged_up_to is not None and stamp <= self.merged_up_to:
                self.diag.count("dropped_late")
                continue
            self.pending.setdefault(stamp, {})[shard] = tracks
            self.first_seen.setdefault(stamp, time.monotonic())
        self.release(time.monotonic())

    def on_timer(self) -> None:
        self.release(time.monotonic())

    def release(self, now: float, everything: bool = False) -> None:
        """Merge the stamps that are complete or waited long enough, oldest first (a
        complete stamp waits for the older ones before it)."""
        window = self.settings.latency_window_s
        while self.pending:
            stamp = min(self.pending)
            complete = len(self.pending[stamp]) == len(self.names)
            if not (complete or everything or now - self.first_seen[stamp] > window):
                return
            self.merge(stamp, complete)

    def merge(self, stamp: int, complete: bool) -> None:
        parts = self.pending.pop(stamp)
        del self.first_seen[stamp]
        self.merged_up_to = stamp
        tracks = self.merger.update(parts, stamp)
        self.pub.publish(encode_tracks(tracks))
        self.diag.count("steps")
        if not complete:
            self.diag.count("steps_incomplete")
        every = self.settings.markers_every
        if every and self.diag.counts["steps"] % every == 0:
            self.markers.publish(encode_track_markers(tracks))
        self.diag.latency_from(stamp)
        for key in ("links", "conflicts", "duplicates"):
            self.diag.counts[key] = getattr(self.merger, key)

    def flush(self) -> None:
        for inbox in self.inboxes:
            inbox.drain()
        self.release(time.monotonic(), everything=True)


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-track-merger", TrackMergerNode, argv,
                    on_shutdown=lambda n: n.flush())


if __name__ == "__main__":
    sys.exit(main())

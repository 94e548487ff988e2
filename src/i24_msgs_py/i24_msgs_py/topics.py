"""Topic and service names and QoS profiles of the i24 graph: the one place they are defined.

The QoS profiles are built on demand (importing this module needs no rclpy).
"""

from __future__ import annotations

import re
from typing import Any

from i24_msgs_py.errors import ConfigError

__all__ = [
    "DIAGNOSTICS_TOPIC",
    "FAN_IN_DEPTH",
    "GET_HOMOGRAPHY_SERVICE",
    "HOMOGRAPHY_TOPIC",
    "NAMESPACE",
    "ROADWAY_BOXES_TOPIC",
    "TRACKS_TOPIC",
    "TRACK_MARKERS_TOPIC",
    "QosKind",
    "boxes_topic",
    "camera_of_topic",
    "image_topic",
    "qos_profile",
    "redacted_image_topic",
    "shard_tracks_topic",
    "truth_boxes_topic",
]

NAMESPACE = "/i24"
HOMOGRAPHY_TOPIC = f"{NAMESPACE}/homography"
GET_HOMOGRAPHY_SERVICE = f"{NAMESPACE}/get_homography"
ROADWAY_BOXES_TOPIC = f"{NAMESPACE}/roadway/boxes"
TRACKS_TOPIC = f"{NAMESPACE}/tracks"
TRACK_MARKERS_TOPIC = f"{NAMESPACE}/tracks/markers"
TRUTH_TOPIC = f"{NAMESPACE}/truth/tracks"    # simulated exact truth (never read by the graph)
GPS_TOPIC = f"{NAMESPACE}/gps/tracks"        # simulated GPS of the instrumented vehicles
DIAGNOSTICS_TOPIC = "/diagnostics"
#: history of the roadway boxes topic: 5 s of 294 cameras at 10 Hz
FAN_IN_DEPTH = 15_000

_CAMERA = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_PER_CAMERA = re.compile(rf"^{NAMESPACE}/([A-Za-z][A-Za-z0-9_]*)/")


def _check_camera(camera_id: str, what: str = "camera id") -> str:
    if not _CAMERA.match(camera_id):
        raise ConfigError(f"{what} {camera_id!r} is not a valid ROS name token "
                          "(letters, digits, '_', starting with a letter)")
    return camera_id


def image_topic(camera_id: str) -> str:
    """``/i24/<cam>/image/compressed`` (sensor_msgs/CompressedImage)."""
    return f"{NAMESPACE}/{_check_camera(camera_id)}/image/compressed"


def redacted_image_topic(camera_id: str) -> str:
    """``/i24/<cam>/image/redacted`` (sensor_msgs/CompressedImage from the redactor)."""
    return f"{NAMESPACE}/{_check_camera(camera_id)}/image/redacted"


def boxes_topic(camera_id: str) -> str:
    """``/i24/<cam>/boxes_image`` (i24_msgs/ImageBoxes from the detector)."""
    return f"{NAMESPACE}/{_check_camera(camera_id)}/boxes_image"


def shard_tracks_topic(shard: str) -> str:
    """``/i24/tracks/shards/<shard>`` (i24_msgs/Tracks of one tracker shard, before the
    merger joins them into ``/i24/tracks``)."""
    return f"{TRACKS_TOPIC}/shards/{_check_camera(shard, 'shard name')}"


def truth_boxes_topic(camera_id: str) -> str:
    """``/i24/<cam>/truth/boxes_image``: simulated truth boxes (never read by the graph)."""
    return f"{NAMESPACE}/{_check_camera(camera_id)}/truth/boxes_image"


def camera_of_topic(topic: str) -> str | None:
    """The camera id of a per-camera topic, or None."""
    match = _PER_CAMERA.match(topic)
    return match.group(1) if match else None


class QosKind:
    """Names of the project's QoS profiles."""

    SENSOR = "sensor"      # images: best effort, keep last 10
    STREAM = "stream"      # boxes, tracks: reliable, keep last 1000 (nothing dropped at 10 Hz)
    FAN_IN = "fan_in"      # every camera's roadway boxes on one topic: reliable, keep last
    #                        FAN_IN_DEPTH (5 s of 294 cameras at 10 Hz: a stall loses nothing)
    LATCHED = "latched"    # homographies: reliable, transient local, keep last 1000
    RECORD = "record"      # recorder subscriptions: reliable, keep all


def qos_profile(kind: str) -> Any:
    """The ``rclpy.qos.QoSProfile`` named ``kind`` (one of :class:`QosKind`)."""
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    reliable, volatile = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
    table = {
        QosKind.SENSOR: (ReliabilityPolicy.BEST_EFFORT, volatile, HistoryPolicy.KEEP_LAST, 10),
        QosKind.STREAM: (reliable, volatile, HistoryPolicy.KEEP_LAST, 1000),
        QosKind.FAN_IN: (reliable, volatile, HistoryPolicy.KEEP_LAST, FAN_IN_DEPTH),
        QosKind.LATCHED: (reliable, DurabilityPolicy.TRANSIENT_LOCAL, HistoryPolicy.KEEP_LAST,
                          1000),
        QosKind.RECORD: (reliable, volatile, HistoryPolicy.KEEP_ALL, 1000),
    }
    if kind not in table:
        raise ValueError(f"unknown QoS kind {kind!r}; known: {', '.join(table)}")
    reliability, durability, history, depth = table[kind]
    return QoSProfile(reliability=reliability, durability=durability, history=history,
                      depth=depth)

"""The parameters of ``i24-tracker``, declared once (ROS-free).

:class:`TrackerNodeSettings` holds the node's own parameters; the tracker's are the
fields of :class:`~i24_track.trackers.config.TrackerConfig` under ``config.`` (defaults:
the chosen preset's).  From these two declarations come the node's ROS parameter
descriptors (:func:`i24_msgs_py.nodes.settings_params.declare_settings`), the parameter
file ``config/tracker.param.yaml`` (the node's own, at their defaults) and the JSON schema
of both ``schema/tracker.schema.json`` (Autoware's layout), written by
``tools/write_schemas.py`` and checked by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, json_schema, setting
from i24_track.shards import parse_shard
from i24_track.trackers.config import TrackerConfig
from i24_track.trackers.registry import TRACKER_NAMES

__all__ = ["CONFIG_PREFIX", "NODE_NAME", "STREAMING_TRACKERS", "TrackerNodeSettings",
           "parameter_file", "parameter_schema"]

#: trackers the node can run (the Oracle needs the truth)
STREAMING_TRACKERS = tuple(n for n in TRACKER_NAMES if n != "oracle")
NODE_NAME = "tracker"
CONFIG_PREFIX = "config."


@dataclass(frozen=True)
class TrackerNodeSettings:
    """The node's own parameters (the tracker's are a :class:`TrackerConfig`)."""

    tracker: str = setting("bytetrack_l2", choices=STREAMING_TRACKERS,
                           doc="tracker preset to run (config.* override its fields)")
    latency_window_s: float = setting(0.5, ge=0, le=10,
                                      doc="longest wait for a late camera (s)")
    markers_every: int = setting(5, ge=0, le=1000,
                                 doc="publish markers every n-th step (0 = never)")
    keep_trajectories: bool = setting(False, doc="also keep every track's states in memory "
                                      "(grows with the run; the published tracks need none)")
    expected_cameras: int = setting(0, ge=0, le=10_000, doc="messages per stamp to wait "
                                    "for (0 = learn from the stream)")
    step_s: float = setting(0.0, ge=0, le=1, doc="tracker step: 0 = one step per stamp "
                            "(synchronized cameras), else the boxes of each interval, each "
                            "compared at its own stamp")
    batch_period_s: float = setting(0.02, ge=0.001, le=1,
                                    doc="longest wait of a message for its batch (s)")
    batch_max_messages: int = setting(1000, ge=1, le=100_000,
                                      doc="a batch this large is taken at once")
    shard: str = setting("", doc="track one shard of the road, NAME:INDEX:DIRECTION:X_MIN:"
                         "X_MAX:OVERLAP (e.g. s1:1:both:2992.5:inf:800; i24_track.shards), "
                         "publishing /i24/tracks/shards/NAME for i24-track-merger; empty: "
                         "the whole road on /i24/tracks")

    def __post_init__(self) -> None:
        check_settings(self)
        if self.shard:
            parse_shard(self.shard, "parameter 'shard'")


def parameter_file() -> dict[str, Any]:
    """``config/tracker.param.yaml``'s content: the node's parameters at their defaults
    (no ``config.*``: each would override the chosen preset's field)."""
    return param_files.parameter_file(NODE_NAME, TrackerNodeSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file (draft-07, Autoware's shape), the preset's
    fields under ``config`` (without defaults: the chosen preset's)."""
    schema = param_files.parameter_schema(NODE_NAME, "i24-tracker", TrackerNodeSettings)
    config = json_schema(TrackerConfig, "overrides of the preset's fields")
    config.pop("$schema")
    config["properties"].pop("name")
    for prop in config["properties"].values():
        prop.pop("default", None)
    node = schema["properties"][NODE_NAME]["properties"]["ros__parameters"]
    node["properties"]["config"] = config           # the same object under "/**"
    return schema

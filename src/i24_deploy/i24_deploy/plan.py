"""One host's part of a deployment: its processes' environment and its nodes.

A camera host runs a homography server, a detector per camera and one roadway projector
for its cameras; a tracker host runs an ``i24-tracker`` per shard (``shard`` set, so it
tracks its boxes only and publishes ``/i24/tracks/shards/<name>``); the merger host runs
``i24-track-merger``; a recording host runs ``i24-record``.  Node names are unique over the
whole deployment (DDS shows every host's nodes to every host).

The environment is ROS 2's own: ``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``
(``SUBNET`` to reach other hosts, ``LOCALHOST`` otherwise) and ``ROS_STATIC_PEERS`` (the
other hosts' addresses, for networks without multicast), plus the deployment's own
variables.
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass
from pathlib import Path

from i24_deploy.deployment import Deployment, HostSpec
from i24_msgs_py.env import DISCOVERY_RANGE_VAR
from i24_msgs_py.launch_file import NodeSpec
from i24_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    ROADWAY_BOXES_TOPIC,
    TRACKS_TOPIC,
    boxes_topic,
    image_topic,
    shard_tracks_topic,
)

__all__ = ["STATIC_PEERS_VAR", "HostPlan", "host_environment", "host_plan", "play_command",
           "recorded_topics"]

STATIC_PEERS_VAR = "ROS_STATIC_PEERS"


@dataclass(frozen=True)
class HostPlan:
    """What ``i24-deploy --host NAME`` starts."""

    host: HostSpec
    environment: dict[str, str]
    nodes: tuple[NodeSpec, ...]

    def shell(self, bin_dir: Path) -> list[str]:
        """The plan as shell lines: the exports, then one command per node."""
        lines = [f"export {k}={shlex.quote(v)}" for k, v in self.environment.items()]
        return lines + [shlex.join(n.command(bin_dir)) for n in self.nodes]


def host_environment(dep: Deployment, name: str) -> dict[str, str]:
    """The ROS variables every process of host ``name`` runs with."""
    host = dep.host(name)
    env: dict[str, str] = {}
    if dep.ros.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(dep.ros.domain_id)
    env[DISCOVERY_RANGE_VAR] = dep.ros.discovery.upper()
    peers = [h.address for h in dep.hosts if h.address and h.name != host.name]
    if dep.ros.discovery == "subnet" and dep.ros.static_peers and peers:
        env[STATIC_PEERS_VAR] = ";".join(peers)
    env.update(dep.ros.environment)
    return env


def _camera_nodes(dep: Deployment, host: HostSpec) -> list[NodeSpec]:
    if not host.cameras:
        return []
    projector = NodeSpec("i24-roadway-projector", f"roadway_projector_{host.name}",
                         {"calibration": dep.calibration, "cameras": list(host.cameras)})
    server = NodeSpec("i24-homography-server", f"homography_server_{host.name}",
                      {"calibration": dep.calibration})
    if dep.detector_mode == "none":
        return [server, projector]
    detector = {"mode": dep.detector_mode}
    if dep.detections_bag:
        detector["detections_bag"] = dep.detections_bag
    return [server, *(NodeSpec("i24-detector", f"detector_{cam}", {"camera_id": cam,
                                                                   **detector})
                      for cam in host.cameras), projector]


def _tracking_nodes(dep: Deployment, host: HostSpec) -> list[NodeSpec]:
    by_name = {s.name: s for s in dep.shards}
    out = []
    for name in host.shards:
        params: dict[str, object] = {"tracker": dep.tracker,
                                     "latency_window_s": dep.latency_window_s}
        if dep.sharded:
            params["shard"] = by_name[name].spec
        out.append(NodeSpec("i24-tracker", f"tracker_{name}", params))
    if host.merger:
        out.append(NodeSpec("i24-track-merger", "track_merger",
                            {"shards": [s.spec for s in dep.shards],
                             "latency_window_s": dep.latency_window_s}))
    return out


def recorded_topics(dep: Deployment) -> list[str]:
    """What a recording host records: the tracks (and each shard's), the roadway boxes
    and the diagnostics."""
    shards = [shard_tracks_topic(s.name) for s in dep.shards] if dep.sharded else []
    return [TRACKS_TOPIC, *shards, ROADWAY_BOXES_TOPIC, DIAGNOSTICS_TOPIC]


def host_plan(dep: Deployment, name: str) -> HostPlan:
    """The environment and nodes of host ``name``."""
    host = dep.host(name)
    nodes = _camera_nodes(dep, host) + _tracking_nodes(dep, host)
    if host.record:
        nodes.append(NodeSpec("i24-record", f"recorder_{host.name}",
                              args=(*recorded_topics(dep), "-o", host.record)))
    return HostPlan(host, host_environment(dep, name), tuple(nodes))


def play_command(dep: Deployment, name: str, bag: str, bin_dir: Path) -> list[str]:
    """argv of ``i24-play`` replaying a scenario bag as host ``name``'s source: its
    cameras' images (its detectors' boxes with ``detector_mode: none``)."""
    topic = boxes_topic if dep.detector_mode == "none" else image_topic
    return [str(bin_dir / "i24-play"), bag, "--topics",
            *(topic(c) for c in dep.host(name).cameras)]

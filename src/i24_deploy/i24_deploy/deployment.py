"""Deployment files: which host runs which cameras, which tracker shards, the merger and the
recorder, and how the hosts find each other over DDS.

    format: i24-deployment
    ros:
      domain_id: 42                   # optional: else the environment's ROS_DOMAIN_ID
      discovery: subnet               # localhost (default) or subnet
      static_peers: true              # ROS_STATIC_PEERS from the hosts' addresses
      environment: {}                 # more variables for every process of every host
    graph:
      calibration: bags/default/calibration
      detector_mode: replay           # model: the RetinaNet; none: no detector nodes, the
      detections_bag: bags/default    #   host's source plays the detectors' boxes (replay)
    tracking:
      tracker: bytetrack_l2
      latency_window_s: 0.5
      overlap_ft: 800                 # each shard tracks this far into its neighbours
      shards:                         # per direction, core x ranges tiling the road
        lo: {direction: both, x_ft: [null, 2992.5]}     # null: the road's end
        hi: {direction: both, x_ft: [2992.5, null]}
    hosts:
      cam1: {address: 10.224.0.1, cameras: [P01C01, P01C02]}
      trk1: {address: 10.224.0.3, shards: [lo]}
      trk2: {address: 10.224.0.4, shards: [hi], merger: true, record: out/tracks}

Paths are taken as written (relative ones from where ``i24-deploy`` runs, as launch
arguments).  Every camera and every shard runs on exactly one host; with more than one
shard exactly one host runs the merger.  Errors name the file and the entry.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import read_yaml_mapping
from i24_msgs_py.topics import image_topic
from i24_track.shards import DEFAULT_OVERLAP_FT, Shard, check_shards
from i24_track.trackers.registry import TRACKER_NAMES

__all__ = ["DETECTOR_MODES", "FORMAT", "Deployment", "HostSpec", "RosSettings", "load_deployment",
           "parse_deployment"]

FORMAT = "i24-deployment"
_DIRECTIONS = {"eb": 1, "wb": -1, "both": 0}
_DISCOVERY = ("localhost", "subnet")
#: replay: detectors publish a bag's boxes per frame; model: the RetinaNet; none: no
#: detectors (the camera host's source publishes the boxes: i24-play of boxes_image)
DETECTOR_MODES = ("replay", "model", "none")


@dataclass(frozen=True)
class RosSettings:
    """How a host's processes find the others (ROS 2's own variables)."""

    domain_id: int | None = None
    discovery: str = "localhost"
    static_peers: bool = True
    environment: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class HostSpec:
    """One host's part of the graph."""

    name: str
    address: str = ""
    cameras: tuple[str, ...] = ()
    shards: tuple[str, ...] = ()
    merger: bool = False
    record: str = ""


@dataclass(frozen=True)
class Deployment:
    """A whole deployment, checked: see the module's docstring for the file."""

    name: str
    ros: RosSettings
    hosts: tuple[HostSpec, ...]
    shards: tuple[Shard, ...]
    calibration: str
    detector_mode: str = "replay"
    detections_bag: str = ""
    tracker: str = "bytetrack_l2"
    latency_window_s: float = 0.5

    def host(self, name: str) -> HostSpec:
        for h in self.hosts:
            if h.name == name:
                return h
        raise ConfigError(f"deployment {self.name}: no host {name!r} (hosts: "
                          f"{', '.join(h.name for h in self.hosts)})")

    @property
    def sharded(self) -> bool:
        """Whether the road is split (else one tracker publishes /i24/tracks itself)."""
        return len(self.shards) > 1

    @property
    def cameras(self) -> list[str]:
        return [c for h in self.hosts for c in h.cameras]


class _Reader:
    """Typed access to a mapping, each refusal naming the file and the key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, where: str, problem: str) -> ConfigError:
        return ConfigError(f"{self.source}: {where}: {problem}")

    def mapping(self, value: Any, where: str, known: tuple[str, ...] | None = None
                ) -> dict[str, Any]:
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise self.fail(where, f"must be a mapping, got {type(value).__name__}")
        unknown = sorted(set(value) - set(known)) if known is not None else []
        if unknown:
            raise self.fail(f"{where}.{unknown[0]}", f"unknown key (known: "
                            f"{', '.join(known or ())})")
        return value

    def get(self, m: Mapping[str, Any], key: str, kind: type | tuple[type, ...], where: str,
            default: Any = None) -> Any:
        value = m.get(key, default)
        if value is None:
            return default
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (isinstance(value, bool) and kind in (int, float)):
            name = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise self.fail(f"{where}.{key}", f"expected {name}, got {value!r}")
        return value

    def names(self, m: Mapping[str, Any], key: str, where: str) -> tuple[str, ...]:
        value = m.get(key) or []
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.fail(f"{where}.{key}", f"expected a list of names, got {value!r}")
        return tuple(value)


def _ros(r: _Reader, data: Any) -> RosSettings:
    m = r.mapping(data, "ros", ("domain_id", "discovery", "static_peers", "environment"))
    domain = r.get(m, "domain_id", int, "ros")
    if domain is not None and not 0 <= domain <= 232:
        raise r.fail("ros.domain_id", f"must be in [0, 232], got {domain}")
    discovery = r.get(m, "discovery", str, "ros", "localhost")
    if discovery not in _DISCOVERY:
        raise r.fail("ros.discovery", f"must be localhost or subnet, got {discovery!r}")
    env = r.mapping(m.get("environment"), "ros.environment")
    return RosSettings(domain, discovery, r.get(m, "static_peers", bool, "ros", True),
                       {str(k): str(v) for k, v in env.items()})


def _shards(r: _Reader, data: Any, overlap: float) -> tuple[Shard, ...]:
    m = r.mapping(data, "tracking.shards")
    if not m:
        return (Shard("road", 0, 0, -math.inf, math.inf, overlap),)
    out = []
    for k, (name, body) in enumerate(m.items()):
        where = f"tracking.shards.{name}"
        b = r.mapping(body, where, ("direction", "x_ft"))
        direction = r.get(b, "direction", str, where, "both")
        if direction not in _DIRECTIONS:
            raise r.fail(f"{where}.direction", f"must be eb, wb or both, got {direction!r}")
        span = b.get("x_ft", [None, None])
        if not (isinstance(span, list) and len(span) == 2 and all(
                v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
                for v in span)):
            raise r.fail(f"{where}.x_ft", f"expected [x_min, x_max] ft (null: the road's "
                         f"end), got {span!r}")
        lo = -math.inf if span[0] is None else float(span[0])
        hi = math.inf if span[1] is None else float(span[1])
        try:
            out.append(Shard(str(name), k, _DIRECTIONS[direction], lo, hi, overlap))
        except ConfigError as exc:
            raise r.fail(where, str(exc)) from None
    try:
        check_shards(out)
    except ConfigError as exc:
        raise r.fail("tracking.shards", str(exc)) from None
    return tuple(out)


def _hosts(r: _Reader, data: Any) -> tuple[HostSpec, ...]:
    m = r.mapping(data, "hosts")
    if not m:
        raise r.fail("hosts", "no hosts")
    out = []
    for name, body in m.items():
        where = f"hosts.{name}"
        b = r.mapping(body, where, ("address", "cameras", "shards", "merger", "record"))
        cameras = r.names(b, "cameras", where)
        for cam in cameras:
            try:
                image_topic(cam)
            except ConfigError as exc:
                raise r.fail(f"{where}.cameras", str(exc)) from None
        out.append(HostSpec(str(name), r.get(b, "address", str, where, ""), cameras,
                            r.names(b, "shards", where), r.get(b, "merger", bool, where, False),
                            r.get(b, "record", str, where, "")))
    return tuple(out)


def _check_placement(r: _Reader, hosts: tuple[HostSpec, ...],
                     shards: tuple[Shard, ...]) -> None:
    """Every camera and every shard on exactly one host; one merger if sharded."""
    for what, names in (("camera", [c for h in hosts for c in h.cameras]),
                        ("shard", [s for h in hosts for s in h.shards])):
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise r.fail("hosts", f"{what}(s) on more than one host: {', '.join(twice)}")
    placed = {s for h in hosts for s in h.shards}
    declared = {s.name for s in shards}
    if placed - declared:
        raise r.fail("hosts", f"shard(s) not in tracking.shards: "
                     f"{', '.join(sorted(placed - declared))}")
    if declared - placed:
        raise r.fail("hosts", f"shard(s) on no host: {', '.join(sorted(declared - placed))}")
    mergers = [h.name for h in hosts if h.merger]
    if len(shards) > 1 and len(mergers) != 1:
        raise r.fail("hosts", f"{len(shards)} shards need exactly one host with merger: true "
                     f"(found {len(mergers)}: {', '.join(mergers) or 'none'})")
    if len(shards) == 1 and mergers:
        raise r.fail(f"hosts.{mergers[0]}.merger", "one tracker needs no merger")
    if not any(h.cameras for h in hosts):
        raise r.fail("hosts", "no host runs a camera")


def parse_deployment(data: Any, source: str = "deployment") -> Deployment:
    """A :class:`Deployment` from a parsed file (``source`` names it in errors)."""
    r = _Reader(source)
    top = r.mapping(data, "top level", ("format", "name", "ros", "graph", "tracking", "hosts"))
    if top.get("format", FORMAT) != FORMAT:
        raise r.fail("format", f"expected {FORMAT!r}, got {top.get('format')!r}")
    graph = r.mapping(top.get("graph"), "graph", ("calibration", "detector_mode",
                                                  "detections_bag"))
    calibration = r.get(graph, "calibration", str, "graph")
    if not calibration:
        raise r.fail("graph.calibration", "required (the calibration folder)")
    mode = r.get(graph, "detector_mode", str, "graph", "replay")
    bag = r.get(graph, "detections_bag", str, "graph", "")
    if mode not in DETECTOR_MODES:
        raise r.fail("graph.detector_mode", f"must be one of {', '.join(DETECTOR_MODES)}, "
                     f"got {mode!r}")
    if mode == "replay" and not bag:
        raise r.fail("graph.detections_bag", "required in replay mode")
    tracking = r.mapping(top.get("tracking"), "tracking", ("tracker", "latency_window_s",
                                                           "overlap_ft", "shards"))
    tracker = r.get(tracking, "tracker", str, "tracking", "bytetrack_l2")
    if tracker not in TRACKER_NAMES or tracker == "oracle":
        raise r.fail("tracking.tracker", f"{tracker!r} is not a streaming tracker")
    window = r.get(tracking, "latency_window_s", float, "tracking", 0.5)
    overlap = r.get(tracking, "overlap_ft", float, "tracking", DEFAULT_OVERLAP_FT)
    shards = _shards(r, tracking.get("shards"), overlap)
    hosts = _hosts(r, top.get("hosts"))
    if len(shards) == 1 and not any(h.shards for h in hosts):
        raise r.fail("hosts", "no host runs the tracker (give one host shards: [road])")
    _check_placement(r, hosts, shards)
    return Deployment(str(top.get("name") or Path(source).stem), _ros(r, top.get("ros")),
                      hosts, shards, calibration, mode, bag, tracker, window)


def load_deployment(path: str | Path) -> Deployment:
    """The deployment file at ``path``, checked."""
    return parse_deployment(read_yaml_mapping(path, what="deployment"), str(path))

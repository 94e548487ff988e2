"""A deployment from the instrument's host assignment (``cam_assignment_294cams.list``).

The list is the production one: ``name=str|host=str|priority=int`` then one ``P01C01|
videonode1|3`` line per camera stream (294 cameras on 9 hosts).  The deployment keeps every
camera on its host, drops (and reports) the cameras without a valid homography in the
calibration, splits the road into ``segments`` per direction at equal camera counts along x,
and places the shards round-robin over the hosts; the last host also runs the merger and
the recorder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.errors import ConfigError
from i24_track.shards import DEFAULT_OVERLAP_FT

__all__ = ["ASSIGNMENT_HEADER", "Assignment", "camera_positions", "deployment_document",
           "read_assignment"]

ASSIGNMENT_HEADER = "name=str|host=str|priority=int"


@dataclass(frozen=True)
class Assignment:
    """The list's rows, in order: camera -> host, and each stream's priority."""

    cameras: tuple[str, ...]
    hosts: tuple[str, ...]
    priorities: tuple[int, ...]

    def host_names(self) -> list[str]:
        """The hosts, in their first camera's order."""
        return list(dict.fromkeys(self.hosts))


def read_assignment(path: str | Path) -> Assignment:
    """The assignment list at ``path``; a bad line is an error naming the file and line."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the assignment list ({exc})") from None
    if not lines or lines[0].strip() != ASSIGNMENT_HEADER:
        raise ConfigError(f"{path}: line 1: expected the header {ASSIGNMENT_HEADER!r}")
    rows: list[tuple[str, str, int]] = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        parts = line.strip().split("|")
        if len(parts) != 3 or not parts[2].lstrip("-").isdigit():
            raise ConfigError(f"{path}: line {n}: expected name|host|priority, got {line!r}")
        rows.append((parts[0], parts[1], int(parts[2])))
    names = [r[0] for r in rows]
    twice = sorted({c for c in names if names.count(c) > 1})
    if twice:
        raise ConfigError(f"{path}: camera(s) listed twice: {', '.join(twice)}")
    if not rows:
        raise ConfigError(f"{path}: no cameras")
    cams, hosts, prios = zip(*rows, strict=True)
    return Assignment(cams, hosts, prios)


def camera_positions(calibration: Calibration) -> dict[str, float]:
    """Camera id -> median roadway x (ft) of its valid sides' state plane correspondence
    points (cameras whose sides have none are left out)."""
    xs = {cam: calibration.correspondence_x(cam, valid_only=True)
          for cam in calibration.camera_ids}
    return {cam: float(np.median(x)) for cam, x in xs.items() if len(x)}


def _boundaries(x: list[float], segments: int) -> list[float]:
    """``segments - 1`` cuts at equal camera counts, midway between neighbouring cameras."""
    order = sorted(x)
    cuts = []
    for k in range(1, segments):
        i = round(k * len(order) / segments)
        cuts.append((order[i - 1] + order[i]) / 2)
    return cuts


def deployment_document(assignment: Assignment, calibration: Calibration,
                        calibration_path: str, segments: int = 2,
                        overlap_ft: float = DEFAULT_OVERLAP_FT,
                        detections_bag: str = "") -> tuple[dict[str, Any], list[str]]:
    """(the deployment file's content, the cameras left out for want of a valid
    homography).  Shards: ``segments`` per direction; on the hosts in turn."""
    valid = {s.camera_id for s in calibration.sides.values() if s.valid}
    positions = camera_positions(calibration)
    kept = [c for c in assignment.cameras if c in valid]
    left_out = [c for c in assignment.cameras if c not in valid]
    with_x = [positions[c] for c in kept if c in positions]
    if segments < 1 or segments > max(1, len(with_x)):
        raise ConfigError(f"segments must be in [1, {len(with_x)}], got {segments}")
    edges = [-math.inf, *_boundaries(with_x, segments), math.inf]
    shards = {f"{d}{k}": {"direction": d, "x_ft": [None if math.isinf(edges[k]) else
                                                    round(edges[k], 1),
                                                    None if math.isinf(edges[k + 1]) else
                                                    round(edges[k + 1], 1)]}
              for d in ("eb", "wb") for k in range(segments)}
    names = assignment.host_names()
    hosts: dict[str, dict[str, Any]] = {h: {"cameras": [c for c, hh in zip(
        assignment.cameras, assignment.hosts, strict=True) if hh == h and c in valid]}
        for h in names}
    for k, shard in enumerate(shards):
        hosts[names[k % len(names)]].setdefault("shards", []).append(shard)
    hosts[names[-1]].update(merger=True, record="out/instrument_tracks")
    graph: dict[str, Any] = {"calibration": calibration_path,
                             "detector_mode": "replay" if detections_bag else "model"}
    if detections_bag:
        graph["detections_bag"] = detections_bag
    doc = {"format": "i24-deployment", "name": "i24-motion-294",
           "ros": {"discovery": "subnet", "static_peers": False},
           "graph": graph,
           "tracking": {"tracker": "bytetrack_l2", "latency_window_s": 0.5,
                        "overlap_ft": overlap_ft, "shards": shards},
           "hosts": hosts}
    return doc, left_out

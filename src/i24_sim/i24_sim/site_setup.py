"""What every generator of a scenario shares: the site with the scenario's artifacts, the
annotators' reference calibration, truth rows as track messages, and ``manifest.json``."""

from __future__ import annotations

import dataclasses
import json
import platform
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_msgs_py.arrays import TracksArray, TrackStatus
from i24_msgs_py.classes import MEAN_SIZE_FT
from i24_sim.drift import DriftModel, reference_calibration
from i24_sim.geometry import Site, builtin_site, calibration_site
from i24_sim.scenario import Scenario, ScenarioError
from i24_sim.traffic import TrafficStats, Trajectories

__all__ = ["GenerationResult", "reference_for", "site_for", "truth_tracks", "write_manifest"]


@dataclass(frozen=True)
class GenerationResult:
    """What was written and how long it took."""

    path: Path
    frames: int
    cameras: int
    detections: int
    truth_boxes: int
    traffic: TrafficStats
    seconds: dict[str, float]


def site_for(scenario: Scenario) -> Site:
    site = (builtin_site(scenario.road) if scenario.road.source == "builtin"
            else calibration_site(scenario.road))
    missing = {int(p) for p in scenario.artifacts.missing_poles}
    if missing:  # App. 8: a pole whose cameras deliver nothing
        site = dataclasses.replace(site, cameras=tuple(c for c in site.cameras
                                                       if c.pole not in missing))
        if not site.cameras:
            raise ScenarioError(f"artifacts.missing_poles: {sorted(missing)} removes every "
                                "camera of the road")
    known = set(site.camera_ids)
    for key in ("masked_regions", "privacy_masks"):
        for cam in getattr(scenario.artifacts, key):
            if cam not in known:
                raise ScenarioError(f"artifacts.{key}.{cam}: no such camera "
                                    f"(cameras: {', '.join(sorted(known))})")
    return site


def reference_for(site: Site, scenario: Scenario, drift: DriftModel, seed: int) -> Calibration:
    ref = reference_calibration(site, drift, scenario.drift.reference_noise_px, seed)
    sides = {}
    for cam in site.cameras:
        for d, ext in cam.extent.items():
            if (cam.camera_id, d) in ref:
                r = ref[(cam.camera_id, d)]
                side = CameraSide(cam.camera_id, d, r.h, r.p, ext, r.image_pts, r.state_pts)
                if scenario.artifacts.side_undefined(side.name):  # App. 8
                    side = CameraSide(cam.camera_id, d, np.full((3, 3), np.nan),
                                      np.full((3, 4), np.nan), ext)
                sides[side.name] = side
    return Calibration(site.roadway, sides, dict(MEAN_SIZE_FT))


def truth_tracks(traj: Trajectories, rows: np.ndarray, stamp: int, x: np.ndarray | None = None,
            y: np.ndarray | None = None) -> TracksArray:
    n = len(rows)
    return TracksArray(
        stamp_ns=stamp, ids=traj.vid[rows].astype(np.uint64),
        x=traj.x[rows] if x is None else x, y=traj.y[rows] if y is None else y,
        length=traj.length[rows], width=traj.width[rows], height=traj.height[rows],
        speed=traj.speed[rows] * traj.direction[rows], direction=traj.direction[rows],
        classes=traj.cls[rows], confidences=np.ones(n),
        status=np.full(n, TrackStatus.CONFIRMED))


def write_manifest(out: Path, scenario: Scenario, seed: int, result: GenerationResult,
                   site: Site, detections_range_ns: list[int] | None = None) -> None:
    """``manifest.json``: scenario, seed, versions, counts, cameras, the covered x range and
    (where known) the first and last stamp with a detection (what i24-eval scores in)."""
    doc = {
        "scenario": dataclasses.asdict(scenario), "seed": seed,
        "versions": {p: version(p) for p in ("numpy", "opencv-python-headless", "eclipse-sumo",
                                             "rosbags")} | {"python": platform.python_version()},
        "counts": {"frames": result.frames, "cameras": result.cameras,
                   "detections": result.detections, "truth_boxes": result.truth_boxes,
                   "vehicles": result.traffic.vehicles,
                   "lane_changes": result.traffic.lane_changes,
                   "collisions": result.traffic.collisions,
                   "teleports": result.traffic.teleports},
        "cameras": {c.camera_id: {"pole": c.pole, "extent": {("EB" if d > 0 else "WB"): e
                                                              for d, e in c.extent.items()}}
                    for c in site.cameras},
        "covered_x_ft": site.covered_x,
        "seconds": result.seconds,
    }
    if detections_range_ns:
        doc["detections_range_ns"] = detections_range_ns
    (out / "manifest.json").write_text(json.dumps(doc, indent=1, default=str))

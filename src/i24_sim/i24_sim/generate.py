"""Generate one scenario into a rosbag2 folder (``i24-sim``).

Contents of the output folder ``OUT``:

* the bag (``metadata.yaml`` + ``OUT.mcap``): per camera ``/i24/<cam>/image/compressed``
  (JPEG frames), ``/i24/<cam>/boxes_image`` (simulated detections) and
  ``/i24/<cam>/truth/boxes_image`` (truth pixel boxes; confidences = visible fraction);
  ``/i24/homography`` (reference H/P per camera-side); ``/i24/truth/tracks`` (exact truth of
  every vehicle) and ``/i24/gps/tracks`` (the instrumented subset, with GPS artifacts);
* ``truth.npz``: exact truth rows (roadway x, y and state plane ``state_x``, ``state_y`` of
  the back-bottom-centre), the instrumented ids and every camera's true P per frame; with
  ``render.plates``, every drawn licence plate (``plate_*``, :class:`i24_sim.plates.PlateLog`);
* ``redactions.json`` (``render.house_camera``): the house and the walkers of that camera as
  the redactions that hide them (:mod:`i24_sim.private`);
* ``calibration/``: the reference calibration in i24_calib's own format;
* ``manifest.json``: scenario, seed, versions, counts.
Same scenario and seed give identical detections and truth.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from matplotlib.path import Path as MplPath
from tqdm import tqdm

from i24_calib.boxes import roadway_to_state_corners
from i24_msgs_py.arrays import Direction, HomographyRecord, HomographySource, ImageBoxesArray
from i24_msgs_py.bag import BagWriter
from i24_msgs_py.errors import BagError
from i24_msgs_py.topics import (
    GPS_TOPIC,
    HOMOGRAPHY_TOPIC,
    TRUTH_TOPIC,
    boxes_topic,
    image_topic,
    truth_boxes_topic,
)
from i24_redact.polygons import RedactionPlan, write_redactions
from i24_sim.corridor import generate_corridor
from i24_sim.detector_model import simulate_detections
from i24_sim.drift import DriftModel
from i24_sim.geometry import Site
from i24_sim.gps import gps_positions, instrumented_vehicles
from i24_sim.plates import PlateLog, plate_truth, plate_visibility
from i24_sim.private import PrivateScene, PrivateTruth, make_private_scene
from i24_sim.render import GroundTexture, make_texture, render_frame
from i24_sim.roadside import Roadside, make_roadside
from i24_sim.scenario import Scenario, ScenarioError
from i24_sim.site_setup import (
    GenerationResult,
    reference_for,
    site_for,
    truth_tracks,
    write_manifest,
)
from i24_sim.traffic import Trajectories, simulate_traffic
from i24_sim.views import project_view

__all__ = ["GPS_TOPIC", "TRUTH_TOPIC", "GenerationResult", "generate"]

_NS = 1_000_000_000


def generate(scenario: Scenario, seed: int, out: str | Path,
             progress: bool = True) -> GenerationResult:
    """Simulate ``scenario`` with ``seed`` and write everything to the folder ``out``
    (``detections.occlusion: boxes``: the corridor-scale streaming path,
    :func:`~i24_sim.corridor.generate_corridor`)."""
    out = Path(out)
    if out.exists():
        raise BagError(out, "exists already; not overwriting (remove it or choose another)")
    if scenario.detections.occlusion == "boxes":
        return generate_corridor(scenario, seed, out, progress)
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    site = site_for(scenario)
    drift = DriftModel(site, scenario.drift, seed)
    reference = reference_for(site, scenario, drift, seed)
    private = _private_scenes(scenario, site, seed)     # a bad house camera fails here
    seconds["geometry"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    traj, stats = simulate_traffic(scenario, site, seed, progress)
    seconds["traffic"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    textures = ({c.camera_id: make_texture(site, c, seed) for c in site.cameras}
                if scenario.render.enabled else {})
    roadsides = ({c.camera_id: make_roadside(site, c, seed) for c in site.cameras}
                 if scenario.render.enabled and scenario.render.roadside else {})
    seconds["textures"] = time.perf_counter() - t0
    scenery = _Scenery(textures, roadsides,
                       PlateLog(traj.vid, seed) if scenario.render.enabled
                       and scenario.render.plates else None, private)
    instrumented = instrumented_vehicles(traj, scenario.gps, seed)
    gps_rows = np.flatnonzero(np.isin(traj.vid, instrumented))
    gps_x, gps_y = gps_positions(traj, gps_rows, scenario.gps, scenario.fps, seed)
    gps_frame = traj.frame[gps_rows]
    start_ns = int(scenario.start_time_s * _NS)
    cams = list(site.cameras)
    true_p = np.zeros((len(cams), scenario.n_frames, 3, 4))
    counts = {"detections": 0, "truth": 0}
    span: list[int] = []
    t0 = time.perf_counter()
    with BagWriter(out) as writer:
        for side in reference.sides.values():
            writer.write(HOMOGRAPHY_TOPIC, start_ns, HomographyRecord(
                side.camera_id, Direction(side.direction), side.h, side.p, start_ns, 0,
                HomographySource.REFERENCE, side.valid))
        for k in tqdm(range(scenario.n_frames), desc="frames", unit="frame",
                      disable=not progress):
            stamp = start_ns + int(round(k * _NS / scenario.fps))
            rows = traj.at_frame(k)
            writer.write(TRUTH_TOPIC, stamp, truth_tracks(traj, rows, stamp))
            g = np.flatnonzero(gps_frame == k)
            writer.write(GPS_TOPIC, stamp, truth_tracks(traj, gps_rows[g], stamp, gps_x[g],
                                                        gps_y[g]))
            corners_world, _ = roadway_to_state_corners(
                traj.x[rows], traj.y[rows], traj.length[rows], traj.width[rows],
                traj.height[rows], traj.direction[rows], site.roadway)
            before = counts["detections"]
            for ci, cam in enumerate(cams):
                camera = drift.camera(cam.camera_id, k / scenario.fps)
                true_p[ci, k] = camera.p
                _write_camera_frame(writer, scenario, cam, camera, scenery, traj, rows,
                                    corners_world, stamp, seed, ci, k, counts)
            if counts["detections"] > before:   # the scored time range's ends (App. 6.1)
                span = [span[0] if span else stamp, stamp]
    seconds["frames"] = time.perf_counter() - t0
    reference.save(out / "calibration")
    state, _ = site.roadway.roadway_to_state(traj.x, traj.y)  # back-bottom-centre, ft
    columns: dict[str, Any] = {f.name: getattr(traj, f.name) for f in dataclasses.fields(traj)}
    columns.update(scenery.plates.arrays() if scenery.plates is not None else {})
    if scenery.private:
        write_redactions(RedactionPlan({c: truth.redactions(start_ns) for c, (_, truth)
                                        in scenery.private.items()}), out / "redactions.json")
    np.savez_compressed(out / "truth.npz", **columns, state_x=state[:, 0],
                        state_y=state[:, 1], instrumented=instrumented,
                        camera_ids=np.array(site.camera_ids), true_p=true_p, fps=scenario.fps,
                        start_ns=start_ns)
    result = GenerationResult(out, scenario.n_frames, len(cams), counts["detections"],
                              counts["truth"], stats, seconds)
    write_manifest(out, scenario, seed, result, site, span or None)
    return result


@dataclass(frozen=True)
class _Scenery:
    """What frames are rendered with, per camera id: ground textures, roadside structures,
    the plate log (render.plates) and the house camera's private scene with its truth."""

    textures: dict[str, GroundTexture]
    roadsides: dict[str, Roadside]
    plates: PlateLog | None
    private: dict[str, tuple[PrivateScene, PrivateTruth]]


def _private_scenes(scenario: Scenario, site: Site, seed: int
                    ) -> dict[str, tuple[PrivateScene, PrivateTruth]]:
    name = scenario.render.house_camera
    if not (scenario.render.enabled and name):
        return {}
    cam = next((c for c in site.cameras if c.camera_id == name), None)
    if cam is None:
        raise ScenarioError(f"render.house_camera: no camera {name!r} in the scenario")
    scene = make_private_scene(site, cam, scenario.render.pedestrians, scenario.duration_s,
                               seed)
    return {name: (scene, PrivateTruth(scene))}


def _write_camera_frame(writer: BagWriter, scenario: Scenario, cam, camera,
                        scenery: _Scenery, traj: Trajectories, rows: np.ndarray,
                        corners_world: np.ndarray, stamp: int, seed: int, ci: int, k: int,
                        counts: dict[str, int]) -> None:
    view = project_view(camera, corners_world, traj.direction[rows], traj.x[rows], cam.extent,
                        scenario.detections.whole_frame)
    classes = traj.cls[rows][view.rows]
    rng = np.random.default_rng([seed, ci, k])
    det_corners, det_cls, det_conf = simulate_detections(
        view, classes, scenario.detections, rng, (camera.width, camera.height))
    blind = scenario.artifacts.masked_regions.get(cam.camera_id)
    if blind is not None and len(det_corners):  # App. 8: the detector sees nothing there
        keep = ~MplPath(blind).contains_points(det_corners.mean(axis=1))
        det_corners, det_cls, det_conf = det_corners[keep], det_cls[keep], det_conf[keep]
    writer.write(boxes_topic(cam.camera_id), stamp, ImageBoxesArray(
        stamp_ns=stamp, camera_id=cam.camera_id, corners=det_corners, classes=det_cls,
        confidences=det_conf))
    writer.write(truth_boxes_topic(cam.camera_id), stamp, ImageBoxesArray(
        stamp_ns=stamp, camera_id=cam.camera_id, corners=view.corners, classes=classes,
        confidences=view.visible))
    counts["detections"] += len(det_cls)
    counts["truth"] += len(classes)
    plate_log, private = scenery.plates, scenery.private.get(cam.camera_id)
    if scenery.textures and k % scenario.render.every_n_frames == 0:
        drawn_cls = traj.cls[rows][view.drawn]
        plates = None
        if plate_log is not None:
            vids = traj.vid[rows][view.drawn]
            on = plate_log.frame_plates(vids)
            regions = plate_truth(view.drawn_corners, drawn_cls, on)
            plates = (regions, on.texts)
            plate_log.add(ci, k, vids, regions, plate_visibility(
                view.drawn_corners, regions, (camera.height, camera.width)))
        if private is not None:
            private[1].add(camera, k / scenario.fps)
        frame = render_frame(scenery.textures[cam.camera_id], camera, view.drawn_corners,
                             drawn_cls, scenario.render, rng, k / scenario.fps, phase=ci,
                             roadside=scenery.roadsides.get(cam.camera_id), plates=plates,
                             private=None if private is None else private[0])
        privacy = scenario.artifacts.privacy_masks.get(cam.camera_id)
        if privacy is not None:
            cv2.fillPoly(frame, [np.round(np.array(privacy)).astype(np.int32)], (0, 0, 0))
        ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY,
                                                scenario.render.jpeg_quality])
        assert ok
        msg = writer.store.types["sensor_msgs/msg/CompressedImage"](
            header=writer.store.types["std_msgs/msg/Header"](
                stamp=writer.store.types["builtin_interfaces/msg/Time"](
                    sec=stamp // _NS, nanosec=stamp % _NS), frame_id=cam.camera_id),
            format="jpeg", data=jpeg.reshape(-1))
        writer.write(image_topic(cam.camera_id), stamp, msg,
                     msgtype="sensor_msgs/msg/CompressedImage")

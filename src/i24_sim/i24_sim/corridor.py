"""Corridor-scale generation (``detections.occlusion: boxes``): hundreds of cameras for an
hour, streamed to a split bag in bounded memory on every core.

SUMO runs in two processes, one per direction (the directions never interact), and each
hands over ``output.block_s`` of truth at a time (:func:`~i24_sim.traffic.traffic_blocks`);
each block is cut into groups of neighbouring
cameras, and a process pool turns every group into its cameras' detections over the whole
block at once (:func:`~i24_sim.block_views.project_block`,
:func:`~i24_sim.block_detections.simulate_block_detections`), already CDR-encoded.  This
process writes the block frame by frame (truth, GPS, every camera's boxes: the bag is in
time order) while SUMO runs on; at most ``_BLOCKS_IN_FLIGHT`` blocks are held (and as many
queued by each SUMO process).

The bag holds what :func:`~i24_sim.generate.generate` writes without frames: per camera
``/i24/<cam>/boxes_image`` (and ``truth/boxes_image`` with ``output.image_truth``),
``/i24/homography``, ``/i24/truth/tracks``, ``/i24/gps/tracks``; ``truth.npz`` holds the
instrumented ids and camera list (the truth rows are in the bag, the cameras' true P are not
kept); ``calibration/`` and ``manifest.json`` as there.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import time
from collections import deque
from collections.abc import Generator
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.path import Path as MplPath
from tqdm import tqdm

from i24_calib.boxes import roadway_to_state_corners
from i24_calib.roadway import RoadwaySystem
from i24_msgs_py.arrays import Direction, HomographyRecord, HomographySource
from i24_msgs_py.bag_split import SplitBagWriter
from i24_msgs_py.cdr import encode_image_boxes_columns
from i24_msgs_py.time_space import TimeSpaceRaster
from i24_msgs_py.topics import (
    GPS_TOPIC,
    HOMOGRAPHY_TOPIC,
    TRUTH_TOPIC,
    boxes_topic,
    truth_boxes_topic,
)
from i24_sim.block_detections import BlockDetections, simulate_block_detections
from i24_sim.block_views import project_block
from i24_sim.drift import DriftModel
from i24_sim.geometry import SimCamera, Site
from i24_sim.gps import GpsLogger
from i24_sim.scenario import DetectionConfig, Scenario
from i24_sim.site_setup import (
    GenerationResult,
    reference_for,
    site_for,
    truth_tracks,
    write_manifest,
)
from i24_sim.traffic import DIRECTIONS, TrafficPart, TrafficStats, Trajectories, traffic_blocks

__all__ = ["INSTRUMENT_PER_CAMERA_HOUR", "generate_corridor"]

_NS = 1_000_000_000
_BLOCKS_IN_FLIGHT = 3
#: Boxes this far outside a camera-side's extent are still projected (they may hide others).
_CANDIDATE_MARGIN_FT = 150.0
#: Camera groups per block and worker (smaller groups balance the pool better).
_GROUPS_PER_WORKER = 2
_IMAGE_BOXES = "i24_msgs/msg/ImageBoxes"
#: The instrument's detection rate: 123,768,540 detections by 234 cameras in an hour (seed).
INSTRUMENT_PER_CAMERA_HOUR = 123_768_540 / 234


@dataclass(frozen=True)
class _BlockTask:
    """One group of cameras over one block (what a pool worker needs, nothing shared)."""

    block: int
    frame0: int                        # the block's first frame
    stamps: np.ndarray                 # (F,) ns of the block's frames
    times: np.ndarray                  # (F,) s since the start
    traj: Trajectories                 # the block's rows near the cameras (_near_group)
    cameras: tuple[tuple[int, SimCamera], ...]   # (camera index, camera)
    roadway: RoadwaySystem
    drift: DriftModel
    cfg: DetectionConfig
    masks: dict[str, list[list[float]]]
    image_truth: bool
    seed: int


@dataclass(frozen=True)
class _CameraBlock:
    """One camera's encoded messages of a block: one per frame."""

    index: int
    boxes: list[bytes]
    truth: list[bytes] | None
    detections: int
    truth_boxes: int
    cpu_s: float        # the worker's CPU time for this camera
    per_frame: np.ndarray   # (F,) detections per frame


def _x_span(cams: tuple[tuple[int, SimCamera], ...]) -> tuple[float, float]:
    xs = [v for _, c in cams for e in c.extent.values() for v in e[:2]]
    return min(xs) - _CANDIDATE_MARGIN_FT, max(xs) + _CANDIDATE_MARGIN_FT


def _near_group(traj: Trajectories, cams: tuple[tuple[int, SimCamera], ...]) -> Trajectories:
    """The block's rows near the group's cameras (what :func:`_run_task` keeps), so that a
    worker is sent its share of the block, not the whole corridor."""
    lo, hi = _x_span(cams)
    return traj.take((traj.x >= lo) & (traj.x <= hi))


def _run_task(task: _BlockTask) -> list[_CameraBlock]:
    """Detections of the task's cameras over its block (in a pool worker)."""
    start = time.process_time()
    traj = task.traj
    lo, hi = _x_span(task.cameras)
    near = np.flatnonzero((traj.x >= lo) & (traj.x <= hi))
    corners, _ = roadway_to_state_corners(traj.x[near], traj.y[near], traj.length[near],
                                          traj.width[near], traj.height[near],
                                          traj.direction[near], task.roadway)
    frame = traj.frame[near] - task.frame0          # (N,) frame within the block
    out = []
    x_near, d_near = traj.x[near], traj.direction[near]
    for ci, cam in task.cameras:
        seen = np.zeros(len(near), bool)
        for d, (x0, x1, _, _) in cam.extent.items():
            seen |= ((d_near == d) & (x_near >= x0 - _CANDIDATE_MARGIN_FT)
                     & (x_near <= x1 + _CANDIDATE_MARGIN_FT))
        sub = np.flatnonzero(seen)
        rot, trans = task.drift.poses(cam.camera_id, task.times)
        size = (cam.camera.width, cam.camera.height)
        view = project_block(cam.camera.k, rot, trans, size, corners[sub], frame[sub],
                             traj.x[near[sub]], traj.direction[near[sub]], cam.extent)
        classes = traj.cls[near[sub[view.rows]]]
        dets = simulate_block_detections(view, classes, task.cfg,
                                         np.random.default_rng([task.seed, ci, task.block]),
                                         size)
        dets = _mask(dets, task.masks.get(cam.camera_id))
        truth = None
        if task.image_truth:
            truth = _encode(task.stamps, cam.camera_id, BlockDetections(
                view.frame, view.corners, classes.astype(np.uint8),
                view.visible.astype(np.float32), view.n_frames))
        boxes = _encode(task.stamps, cam.camera_id, dets)
        now = time.process_time()
        out.append(_CameraBlock(ci, boxes, truth, len(dets), len(view), now - start,
                                np.diff(dets.frame_bounds())))
        start = now
    return out


def _mask(dets: BlockDetections, blind: list[list[float]] | None) -> BlockDetections:
    """Drop the detections whose centre is in the camera's blind polygon (App. 8)."""
    if blind is None or not len(dets):
        return dets
    keep = ~MplPath(blind).contains_points(dets.corners.mean(axis=1))
    return BlockDetections(dets.frame[keep], dets.corners[keep], dets.classes[keep],
                           dets.confidences[keep], dets.n_frames)


def _encode(stamps: np.ndarray, camera_id: str, dets: BlockDetections) -> list[bytes]:
    """One ImageBoxes message per frame of the block (empty frames included)."""
    b = dets.frame_bounds()
    return [encode_image_boxes_columns(int(stamps[f]), camera_id, dets.corners[b[f]:b[f + 1]],
                                       dets.classes[b[f]:b[f + 1]],
                                       dets.confidences[b[f]:b[f + 1]])
            for f in range(dets.n_frames)]


def _groups(cameras: list[SimCamera], n: int) -> list[tuple[tuple[int, SimCamera], ...]]:
    """``n`` groups of neighbouring cameras (by their extents' start along x)."""
    order = sorted(range(len(cameras)),
                   key=lambda i: min(e[0] for e in cameras[i].extent.values()))
    parts = np.array_split(np.array(order), min(n, len(order)))
    return [tuple((int(i), cameras[int(i)]) for i in part) for part in parts if len(part)]


class _Writer:
    """Writes finished blocks frame by frame: truth, GPS, then every camera's boxes."""

    def __init__(self, writer: SplitBagWriter, cameras: list[SimCamera], gps: GpsLogger,
                 image_truth: bool, raster: TimeSpaceRaster) -> None:
        self.writer, self.cameras, self.gps, self.raster = writer, cameras, gps, raster
        self.per_camera = np.zeros(len(cameras), np.int64)
        self.boxes_topics = [boxes_topic(c.camera_id) for c in cameras]
        self.truth_topics = [truth_boxes_topic(c.camera_id) for c in cameras]
        for topic in self.boxes_topics:
            writer.add_topic(topic, _IMAGE_BOXES)
        if image_truth:
            for topic in self.truth_topics:
                writer.add_topic(topic, _IMAGE_BOXES)
        self.detections = self.truth_boxes = 0
        self.span: list[int] = []          # first and last stamp with a detection
        self.cpu_s = self.write_s = 0.0

    def block(self, traj: Trajectories, stamps: np.ndarray, frame0: int,
              futures: list[Future]) -> None:
        parts = sorted((r for f in futures for r in f.result()), key=lambda r: r.index)
        t0 = time.perf_counter()
        rows = np.flatnonzero(self.gps.carries(traj.vid))
        gps_x, gps_y = self.gps.positions(traj, rows)
        gps_frame = traj.frame[rows]
        for f, stamp in enumerate(stamps.tolist()):
            here = traj.at_frame(frame0 + f)
            self.writer.write(TRUTH_TOPIC, stamp, truth_tracks(traj, here, stamp))
            g = np.flatnonzero(gps_frame == frame0 + f)
            self.writer.write(GPS_TOPIC, stamp, truth_tracks(traj, rows[g], stamp, gps_x[g],
                                                             gps_y[g]))
            for part in parts:
                self.writer.write_raw(self.boxes_topics[part.index], stamp, part.boxes[f])
                if part.truth is not None:
                    self.writer.write_raw(self.truth_topics[part.index], stamp, part.truth[f])
        self.raster.add(stamps[traj.frame - frame0], traj.x, traj.direction, traj.speed)
        busy = np.flatnonzero(np.sum([p.per_frame for p in parts], axis=0))
        if len(busy):
            self.span = [self.span[0] if self.span else int(stamps[busy[0]]),
                         int(stamps[busy[-1]])]
        for p in parts:
            self.per_camera[p.index] += p.detections
        self.detections += sum(p.detections for p in parts)
        self.truth_boxes += sum(p.truth_boxes for p in parts)
        self.cpu_s += sum(p.cpu_s for p in parts)
        self.write_s += time.perf_counter() - t0


def generate_corridor(scenario: Scenario, seed: int, out: Path,
                      progress: bool = True) -> GenerationResult:
    """Simulate ``scenario`` (``detections.occlusion: boxes``) into the new folder ``out``."""
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    site = site_for(scenario)
    drift = DriftModel(site, scenario.drift, seed)
    reference = reference_for(site, scenario, drift, seed)
    seconds["geometry"] = time.perf_counter() - t0
    cfg = scenario.output
    workers = cfg.workers or os.cpu_count() or 1
    block_frames = max(1, int(round(cfg.block_s * scenario.fps)))
    cameras = list(site.cameras)
    groups = _groups(cameras, workers * _GROUPS_PER_WORKER)
    start_ns = int(scenario.start_time_s * _NS)
    gps = GpsLogger(scenario.gps, scenario.fps, seed)
    t0 = time.perf_counter()
    split = int(cfg.split_mb * 2**20) or None
    context = multiprocessing.get_context("forkserver")
    with SplitBagWriter(out, max_bytes=split) as bag, \
            ProcessPoolExecutor(workers, mp_context=context) as pool, \
            tqdm(total=scenario.n_frames, desc="corridor", unit="frame",
                 disable=not progress) as bar:
        for side in reference.sides.values():
            bag.write(HOMOGRAPHY_TOPIC, start_ns, HomographyRecord(
                side.camera_id, Direction(side.direction), side.h, side.p, start_ns, 0,
                HomographySource.REFERENCE, side.valid))
        raster = TimeSpaceRaster(start_ns, scenario.duration_s, site.covered_x)
        writer = _Writer(bag, cameras, gps, cfg.image_truth, raster)
        pending: deque[tuple[Trajectories, np.ndarray, int, list[Future]]] = deque()
        blocks = _merged_blocks(scenario, site, seed, block_frames, context)
        frame0, block = 0, 0
        while True:
            try:
                traj = next(blocks)
            except StopIteration as done:
                stats: TrafficStats = done.value
                break
            n = min(block_frames, scenario.n_frames - frame0)
            frames = frame0 + np.arange(n)
            stamps = start_ns + np.round(frames * _NS / scenario.fps).astype(np.int64)
            futures = [pool.submit(_run_task, _BlockTask(
                block, frame0, stamps, frames / scenario.fps, _near_group(traj, group), group,
                site.roadway, drift, scenario.detections, scenario.artifacts.masked_regions,
                cfg.image_truth, seed))
                for group in groups]
            pending.append((traj, stamps, frame0, futures))
            while len(pending) >= _BLOCKS_IN_FLIGHT:
                _write_oldest(writer, pending, bar)
            frame0, block = frame0 + n, block + 1
        while pending:
            _write_oldest(writer, pending, bar)
    seconds["frames"] = time.perf_counter() - t0
    seconds["detections_cpu"] = writer.cpu_s    # summed over the pool's workers
    seconds["writing"] = writer.write_s         # this process: truth, GPS, the bag
    reference.save(out / "calibration")
    _figures(out / "figures", writer, scenario)
    np.savez_compressed(out / "truth.npz", instrumented=gps.instrumented,
                        camera_ids=np.array(site.camera_ids), fps=scenario.fps,
                        start_ns=start_ns, n_frames=scenario.n_frames)
    result = GenerationResult(out, scenario.n_frames, len(cameras), writer.detections,
                              writer.truth_boxes, stats, seconds)
    write_manifest(out, scenario, seed, result, site, writer.span or None)
    return result


def _traffic_process(scenario: Scenario, site: Site, seed: int, block_frames: int,
                     part: TrafficPart, queue: multiprocessing.Queue) -> None:
    """One direction's SUMO run, its blocks put on ``queue``, then its TrafficStats (or the
    error's text)."""
    try:
        blocks = traffic_blocks(scenario, site, seed, block_frames, False, part)
        while True:
            try:
                queue.put(next(blocks))
            except StopIteration as done:
                queue.put(done.value)
                return
    except Exception as exc:   # the parent names it; a traceback here would be lost
        queue.put(f"{type(exc).__name__}: {exc}")


def _merged_blocks(scenario: Scenario, site: Site, seed: int, block_frames: int,
                   context: Any) -> Generator[Trajectories, None, TrafficStats]:
    """Both directions' blocks, merged (rows by frame, then vehicle); returns the summed
    TrafficStats.  Vehicle numbers: EB even, WB odd."""
    parts = [TrafficPart((d,), len(DIRECTIONS), i) for i, d in enumerate(DIRECTIONS)]
    queues = [context.Queue(_BLOCKS_IN_FLIGHT) for _ in parts]
    procs = [context.Process(target=_traffic_process, daemon=True,
                             args=(scenario, site, seed, block_frames, part, q),
                             name=f"sumo-{part.directions[0]}")
             for part, q in zip(parts, queues, strict=True)]
    for proc in procs:
        proc.start()
    try:
        while True:
            got = [q.get() for q in queues]
            for item in got:
                if isinstance(item, str):
                    raise RuntimeError(f"SUMO ({item})")
            if all(isinstance(g, TrafficStats) for g in got):
                return TrafficStats(*(sum(getattr(g, f) for g in got) for f in
                                      ("collisions", "teleports", "lane_changes", "vehicles")))
            block = Trajectories.concatenate([g for g in got if isinstance(g, Trajectories)])
            order = np.lexsort((block.vid, block.frame))
            yield Trajectories(*(getattr(block, f.name)[order]
                                 for f in dataclasses.fields(Trajectories)))
    finally:
        for proc in procs:
            proc.kill()
            proc.join()


def _figures(folder: Path, writer: _Writer, scenario: Scenario) -> None:
    """``time_space_truth.png`` (every vehicle's speed over x and time, per direction: the
    stop-and-go waves) and ``detections_per_camera.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir()
    writer.raster.save_png(folder / "time_space_truth.png",
                           f"{scenario.name}: truth speed", colour="value")
    hours = scenario.duration_s / 3600.0
    order = np.argsort([min(e[0] for e in c.extent.values()) for c in writer.cameras])
    fig, ax = plt.subplots(figsize=(16, 4.5))
    ax.bar(np.arange(len(order)), writer.per_camera[order] / hours, width=1.0)
    ax.axhline(INSTRUMENT_PER_CAMERA_HOUR, color="k", ls="--",
               label=f"I-24 MOTION: {INSTRUMENT_PER_CAMERA_HOUR:,.0f} per camera-hour")
    ax.set_xticks(np.arange(len(order))[::6],
                  [writer.cameras[i].camera_id for i in order[::6]], rotation=90,
                  fontsize=7)
    ax.set_ylabel("detections per hour")
    ax.set_title(f"{scenario.name}: detections per camera (median "
                 f"{np.median(writer.per_camera) / hours:,.0f} per camera-hour)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(folder / "detections_per_camera.png", dpi=110)
    plt.close(fig)


def _write_oldest(writer: _Writer, pending: deque, bar: tqdm) -> None:
    traj, stamps, frame0, futures = pending.popleft()
    writer.block(traj, stamps, frame0, futures)
    bar.update(len(stamps))
    bar.set_postfix(detections=f"{writer.detections:,}", refresh=False)

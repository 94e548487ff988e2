"""Freeway traffic from SUMO (libsumo, headless): both directions, 4 lanes each, the I-24
class mix and sizes, lane changes, and a temporary bottleneck that sends a stop-and-go wave
upstream through the cameras.

The network is one straight road per direction in SUMO's own frame, split into upstream,
bottleneck and downstream edges; SUMO's distance along it is roadway x (EB) or
``length - x`` (WB).  SUMO reports front-bumper positions; they are mapped to the
back-bottom-centre reference of the roadway boxes: ``x = front - d * length``.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_msgs_py.classes import MEAN_SIZE_FT, VehicleClass, class_from_name
from i24_sim.geometry import Site, lane_centres
from i24_sim.scenario import Scenario, ScenarioError

__all__ = ["DIRECTIONS", "TrafficPart", "TrafficStats", "Trajectories", "simulate_traffic",
           "sumo_binary", "traffic_blocks"]

FT_PER_M = 1.0 / 0.3048
MPH_TO_MPS = 0.44704
_SIZE_JITTER = 0.05
_LANE_CHANGE_S = 3.0
_NECK_LENGTH_FT = 300.0     # the bottleneck edge's length
DIRECTIONS = ("eb", "wb")   # SUMO's names of the two roads


@dataclass(frozen=True)
class Trajectories:
    """Exact truth: one row per vehicle and frame (all arrays (R,)), roadway ft.

    Attributes:
        frame: frame index from 0.  vid: vehicle number.  x: back-bottom-centre ft.
        y: corrected roadway y ft.  speed: ft/s along travel (>= 0).  direction: +1 / -1.
        length, width, height: ft (per vehicle, constant).  cls: class id.
    """

    frame: np.ndarray
    vid: np.ndarray
    x: np.ndarray
    y: np.ndarray
    speed: np.ndarray
    direction: np.ndarray
    length: np.ndarray
    width: np.ndarray
    height: np.ndarray
    cls: np.ndarray

    @classmethod
    def concatenate(cls, parts: list[Trajectories]) -> Trajectories:
        """One table of consecutive blocks (each sorted by frame, frames increasing)."""
        names = [f.name for f in dataclasses.fields(cls)]
        if not parts:
            return cls(*(np.zeros(0, dt) for dt in (np.int64, np.int64, float, float, float,
                                                     np.int8, float, float, float, np.uint8)))
        return cls(*(np.concatenate([getattr(p, n) for p in parts]) for n in names))

    def __len__(self) -> int:
        return len(self.frame)

    def take(self, index: np.ndarray) -> Trajectories:
        """The rows ``index`` (a mask or indices)."""
        return Trajectories(*(getattr(self, f.name)[index] for f in dataclasses.fields(self)))

    def at_frame(self, k: int) -> np.ndarray:
        """Row indices of frame ``k`` (rows are sorted by frame)."""
        lo, hi = np.searchsorted(self.frame, [k, k + 1])
        return np.arange(lo, hi)


@dataclass(frozen=True)
class TrafficStats:
    """What SUMO reported: collisions, teleports, lane changes, distinct vehicles."""

    collisions: int
    teleports: int
    lane_changes: int
    vehicles: int


def sumo_binary() -> str:
    """Path of SUMO's ``netconvert`` (checks the install; clear hint when missing)."""
    here = Path(sys.executable).parent / "netconvert"
    found = str(here) if here.exists() else shutil.which("netconvert")
    if not found:
        raise ScenarioError("SUMO is not installed: run `make setup` (it installs "
                            "eclipse-sumo and libsumo from PyPI)")
    return found


def _write_network(folder: Path, length_m: float, split_m: tuple[float, float],
                   lanes: int, speed: float, directions: tuple[str, ...]) -> Path:
    a, b = split_m
    nodes = ["<nodes>"]
    edges = ["<edges>"]
    for d, y in (("eb", 0.0), ("wb", 100.0)):
        if d not in directions:
            continue
        for i, x in enumerate((0.0, a, b, length_m)):
            nodes.append(f'  <node id="{d}{i}" x="{x:.3f}" y="{y}"/>')
        for i, name in enumerate(("up", "neck", "down")):
            edges.append(f'  <edge id="{d}_{name}" from="{d}{i}" to="{d}{i + 1}" '
                         f'numLanes="{lanes}" speed="{speed:.3f}"/>')
    (folder / "net.nod.xml").write_text("\n".join([*nodes, "</nodes>"]))
    (folder / "net.edg.xml").write_text("\n".join([*edges, "</edges>"]))
    net = folder / "net.net.xml"
    result = subprocess.run([sumo_binary(), "--node-files", str(folder / "net.nod.xml"),
                             "--edge-files", str(folder / "net.edg.xml"), "--no-turnarounds",
                             "true", "-o", str(net)], capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"netconvert failed: {result.stderr[-2000:]}")
    return net


def _write_routes(folder: Path, scenario: Scenario,
                  directions: tuple[str, ...]) -> tuple[Path, dict[str, int]]:
    mix = {class_from_name(k): v for k, v in scenario.traffic.class_mix.items() if v > 0}
    total = sum(mix.values())
    end = scenario.traffic.warmup_s + scenario.duration_s + 1
    lines = ["<routes>"]
    type_class = {}
    for cls in mix:
        length, width, height = (v / FT_PER_M for v in MEAN_SIZE_FT[cls])
        name = cls.name.lower()
        type_class[name] = int(cls)
        vclass = "truck" if cls.name in ("SEMI", "TRUCK") else (
            "motorcycle" if cls.name == "MOTORCYCLE" else "passenger")
        lines.append(f'  <vType id="{name}" vClass="{vclass}" length="{length:.3f}" '
                     f'width="{width:.3f}" height="{height:.3f}" minGap="2.0" '
                     f'speedFactor="normc(1.0,0.1,0.6,1.4)" lcStrategic="1" '
                     f'lcSpeedGain="1.5"/>')
    for d in directions:
        lines.append(f'  <route id="{d}" edges="{d}_up {d}_neck {d}_down"/>')
    warm = scenario.traffic.warmup_s
    segments = scenario.traffic.demand_segments()
    for i, (start, veh_h) in enumerate(segments):
        begin = max(0.0, start + warm)
        stop = min(end, segments[i + 1][0] + warm) if i + 1 < len(segments) else end
        if stop <= begin or veh_h <= 0:
            continue
        suffix = f"_{i}" if len(segments) > 1 else ""
        for d in directions:
            for cls, share in mix.items():
                rate = veh_h * share / total
                lines.append(f'  <flow id="{d}_{cls.name.lower()}{suffix}" '
                             f'type="{cls.name.lower()}" route="{d}" begin="{begin:.1f}" '
                             f'end="{stop:.1f}" vehsPerHour="{rate:.2f}" departLane="random" '
                             'departSpeed="max" departPos="base"/>')
    lines.append("</routes>")
    path = folder / "routes.rou.xml"
    path.write_text("\n".join(lines))
    return path, type_class


def simulate_traffic(scenario: Scenario, site: Site, seed: int,
                     progress: bool = True) -> tuple[Trajectories, TrafficStats]:
    """Run SUMO for warm-up + duration at 1/fps steps; return the recorded truth."""
    _, per_step = sumo_step(scenario)
    whole = -(-scenario.n_frames // per_step) * per_step     # whole SUMO steps
    blocks = traffic_blocks(scenario, site, seed, whole, progress)
    parts = []
    while True:
        try:
            parts.append(next(blocks))
        except StopIteration as done:
            return Trajectories.concatenate(parts), done.value


@dataclass(frozen=True)
class TrafficPart:
    """Which directions one SUMO run simulates, and how its vehicles are numbered
    (``n * vid_stride + vid_offset`` for its ``n``-th vehicle): the two directions never
    interact, so they can run as two simulations on two cores."""

    directions: tuple[str, ...] = DIRECTIONS
    vid_stride: int = 1
    vid_offset: int = 0

    def __post_init__(self) -> None:
        if not self.directions or set(self.directions) - set(DIRECTIONS):
            raise ScenarioError(f"TrafficPart.directions: some of {DIRECTIONS}, got "
                                f"{self.directions}")
        if self.vid_stride < 1 or not 0 <= self.vid_offset < self.vid_stride:
            raise ScenarioError("TrafficPart: needs vid_stride >= 1 and 0 <= vid_offset < "
                                "vid_stride")

    def sizes_rng(self, seed: int) -> np.random.Generator:
        whole = self == TrafficPart()
        return np.random.default_rng(seed if whole else [seed, self.vid_offset])


def traffic_blocks(scenario: Scenario, site: Site, seed: int, block_frames: int,
                   progress: bool = True, part: TrafficPart = TrafficPart()
                   ) -> Generator[Trajectories, None, TrafficStats]:
    """Run SUMO and yield the recorded truth in blocks of ``block_frames`` frames (the last
    may be shorter; memory stays that of one block), of the directions of ``part``.  The
    generator's return value (the ``StopIteration`` value) is the run's
    :class:`TrafficStats`."""
    import libsumo
    from libsumo import constants as tc

    if block_frames < 1:
        raise ScenarioError(f"block_frames: must be >= 1, got {block_frames}")
    cfg = scenario.traffic
    length_ft = site.x_range[1] - site.x_range[0]
    neck = (cfg.bottleneck_x_ft, cfg.bottleneck_x_ft + _NECK_LENGTH_FT)
    split_m = (neck[0] / FT_PER_M, neck[1] / FT_PER_M)
    step, per_step = sumo_step(scenario)
    if block_frames % per_step:
        raise ScenarioError(f"output.block_s: {block_frames} frames is not a whole number of "
                            f"SUMO steps ({per_step} frames each)")
    with tempfile.TemporaryDirectory(prefix="i24sim_") as tmp:
        folder = Path(tmp)
        net = _write_network(folder, length_ft / FT_PER_M, split_m, site.lanes,
                             cfg.speed_limit_mph * MPH_TO_MPS, part.directions)
        routes, type_class = _write_routes(folder, scenario, part.directions)
        libsumo.start(["sumo", "-n", str(net), "-r", str(routes), "--step-length", f"{step}",
                       "--seed", str(seed), "--no-step-log", "true", "--no-warnings", "true",
                       "--lanechange.duration", f"{_LANE_CHANGE_S}",
                       "--step-method.ballistic", "true", "--time-to-teleport", "-1",
                       "--collision.action", "warn", "--default.action-step-length",
                       f"{cfg.action_step_s or step}"])
        try:
            return (yield from _run(libsumo, tc, scenario, site, seed, type_class, length_ft,
                                    block_frames, progress, part))
        finally:
            libsumo.close()


class _Recorder:
    """Per-step SUMO subscription results -> rows ``[frame, vid, dist, lane, lat, speed,
    dir]`` (dist ft along the direction's road), lane changes counted on the way."""

    def __init__(self, tc, edge_offset_ft: dict[str, float], part: TrafficPart) -> None:
        self.tc = tc
        self.part = part
        self.edge_offset_ft = edge_offset_ft
        self.vids: dict[str, int] = {}
        self.last_lane = np.full(1024, -1, np.int64)   # per vehicle number; -1: not seen
        self.lane_changes = 0

    def number(self, vid: str) -> int:
        n = self.vids.setdefault(vid, len(self.vids))
        if n >= len(self.last_lane):
            self.last_lane = np.concatenate([self.last_lane, np.full(len(self.last_lane), -1)])
        return n

    def rows(self, frame: int, results: dict) -> np.ndarray:
        tc = self.tc
        values = list(results.values())
        roads = [r[tc.VAR_ROAD_ID] for r in values]
        n = np.fromiter((self.vids[v] for v in results), np.int64, len(values))
        lane = np.fromiter((r[tc.VAR_LANE_INDEX] for r in values), np.int64, len(values))
        pos = np.fromiter((r[tc.VAR_LANEPOSITION] for r in values), float, len(values))
        lat = np.fromiter((r[tc.VAR_LANEPOSITION_LAT] for r in values), float, len(values))
        speed = np.fromiter((r[tc.VAR_SPEED] for r in values), float, len(values))
        offset = np.array([self.edge_offset_ft.get(r, np.nan) for r in roads])
        eb = np.array([r.startswith("eb") for r in roads])
        last = self.last_lane[n]
        self.lane_changes += int(((last >= 0) & (last != lane)).sum())
        self.last_lane[n] = lane
        vid = n * self.part.vid_stride + self.part.vid_offset
        return np.column_stack([np.full(len(values), frame), vid, offset + pos * FT_PER_M,
                                lane, lat * FT_PER_M, speed * FT_PER_M,
                                np.where(eb, 1.0, -1.0)])


def _run(libsumo, tc, scenario: Scenario, site: Site, seed: int,
         type_class: dict[str, int], length_ft: float, block_frames: int,
         progress: bool, part: TrafficPart) -> Generator[Trajectories, None, TrafficStats]:
    cfg = scenario.traffic
    rng = part.sizes_rng(seed)
    step, per_step = sumo_step(scenario)
    warm = int(round(cfg.warmup_s / step))
    samples = (scenario.n_frames - 1) // per_step + 1 + int((scenario.n_frames - 1) % per_step > 0)
    total = warm + samples
    neck_end = warm + int(round((cfg.bottleneck_start_s + cfg.bottleneck_duration_s) / step))
    neck_start = max(0, warm + int(round(cfg.bottleneck_start_s / step)))
    if neck_end <= neck_start:      # over before SUMO starts, or of no duration: never
        neck_start = neck_end = -1
    free_speed = cfg.speed_limit_mph * MPH_TO_MPS
    edge_offset_ft = {}
    for d in part.directions:
        offset = 0.0
        for name in ("up", "neck", "down"):
            edge_offset_ft[f"{d}_{name}"] = offset
            offset += libsumo.lane.getLength(f"{d}_{name}_0") * FT_PER_M
    centres = lane_centres(site.lanes, site.lane_width)
    recorder = _Recorder(tc, edge_offset_ft, part)
    block_start = 0
    sizes: dict[int, tuple[float, float, float, int]] = {}
    rows: list[np.ndarray] = []
    collisions = teleports = 0
    variables = [tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_LANE_INDEX, tc.VAR_SPEED,
                 tc.VAR_LANEPOSITION_LAT]
    for k in tqdm(range(total), desc="SUMO", unit="step", disable=not progress,
                  leave=False):
        if k in (neck_start, neck_end):
            _set_bottleneck(libsumo, site.lanes, cfg.bottleneck_lanes_closed,
                            cfg.bottleneck_speed_mph * MPH_TO_MPS if k == neck_start
                            else free_speed, closed=k == neck_start,
                            directions=part.directions)
        libsumo.simulationStep()
        collisions += libsumo.simulation.getCollidingVehiclesNumber()
        teleports += libsumo.simulation.getStartingTeleportNumber()
        for vid in libsumo.simulation.getDepartedIDList():
            n = recorder.number(vid)
            cls = type_class[libsumo.vehicle.getTypeID(vid)]
            mean: np.ndarray = np.array(MEAN_SIZE_FT[VehicleClass(cls)]) * np.clip(
                1 + _SIZE_JITTER * rng.standard_normal(3), 0.8, 1.2)
            libsumo.vehicle.setLength(vid, mean[0] / FT_PER_M)
            libsumo.vehicle.setWidth(vid, mean[1] / FT_PER_M)
            sizes[n * part.vid_stride + part.vid_offset] = (mean[0], mean[1], mean[2], cls)
            libsumo.vehicle.subscribe(vid, variables)
        if k < warm:
            continue
        frame = (k - warm) * per_step
        results = libsumo.vehicle.getAllSubscriptionResults()
        if results:
            rows.append(recorder.rows(frame, results))
        # a block is done once the sample at its end (the last frame without upsampling) is in
        while block_start < scenario.n_frames and (
                frame >= block_start + block_frames - (per_step == 1) or k == total - 1):
            end = min(block_start + block_frames, scenario.n_frames)
            data = np.concatenate(rows) if rows else np.zeros((0, 7))
            rows = [data[data[:, 0] >= end]]        # the next block starts from there
            traj = _to_trajectories(data[np.isfinite(data[:, 2])], sizes, centres, site,
                                    length_ft)
            if per_step > 1:
                traj = upsample(traj, per_step)
            yield traj.take((traj.frame >= block_start) & (traj.frame < end))
            block_start = end
    return TrafficStats(collisions, teleports, recorder.lane_changes, len(recorder.vids))


def sumo_step(scenario: Scenario) -> tuple[float, int]:
    """SUMO's step (s) and the frames per step (``traffic.sumo_step_s``; 0: one frame)."""
    step = scenario.traffic.sumo_step_s or 1.0 / scenario.fps
    per_step = int(round(step * scenario.fps))
    if per_step < 1 or abs(per_step - step * scenario.fps) > 1e-9:
        raise ScenarioError(f"traffic.sumo_step_s: {step:g} s is not a whole number of "
                            f"frames at {scenario.fps:g} fps")
    return step, per_step


def upsample(traj: Trajectories, per_step: int) -> Trajectories:
    """Rows at every frame from samples every ``per_step`` frames: x, y and speed linearly
    interpolated between a vehicle's consecutive samples (a vehicle seen at one sample only,
    or last seen at a block's end, keeps just its samples)."""
    order = np.lexsort((traj.frame, traj.vid))
    vid, frame = traj.vid[order], traj.frame[order]
    pair = np.flatnonzero((vid[1:] == vid[:-1]) & (frame[1:] - frame[:-1] == per_step))
    a, b = order[pair], order[pair + 1]
    j = np.tile(np.arange(1, per_step), len(pair))
    a, b = np.repeat(a, per_step - 1), np.repeat(b, per_step - 1)
    w = j / per_step
    new = {f.name: getattr(traj, f.name)[a] for f in dataclasses.fields(Trajectories)}
    new["frame"] = traj.frame[a] + j
    for name in ("x", "y", "speed"):
        v = getattr(traj, name)
        new[name] = v[a] + w * (v[b] - v[a])
    both = Trajectories.concatenate([traj, Trajectories(**new)])
    return both.take(np.lexsort((both.vid, both.frame)))


def _set_bottleneck(libsumo, lanes: int, n_closed: int, speed: float,
                    closed: bool, directions: tuple[str, ...]) -> None:
    """Close the ``n_closed`` rightmost lanes of each bottleneck edge and limit its speed."""
    for d in directions:
        libsumo.edge.setMaxSpeed(f"{d}_neck", speed)
        for lane in range(min(n_closed, lanes - 1)):
            libsumo.lane.setDisallowed(f"{d}_neck_{lane}",
                                       ["passenger", "truck", "motorcycle"] if closed else [])


def _to_trajectories(data: np.ndarray, sizes: dict[int, tuple[float, float, float, int]],
                     centres: np.ndarray, site: Site, length_ft: float) -> Trajectories:
    frame, vid = data[:, 0].astype(np.int64), data[:, 1].astype(np.int64)
    dist, lane, lat, speed, d = data[:, 2], data[:, 3].astype(np.int64), data[:, 4], \
        data[:, 5], data[:, 6].astype(np.int8)
    uniq, idx = np.unique(vid, return_inverse=True)
    size = np.array([sizes[int(v)] for v in uniq]).reshape(-1, 4)
    length, width, height, cls = size[idx, 0], size[idx, 1], size[idx, 2], size[idx, 3]
    # SUMO lane 0 is the rightmost (outermost) lane; lateral offset is positive to the left.
    lane_y = centres[site.lanes - 1 - lane]
    y_abs = lane_y - lat  # towards the median (left) reduces |y|
    front = np.where(d > 0, site.x_range[0] + dist, site.x_range[0] + length_ft - dist)
    x = front - d * length
    order = np.lexsort((vid, frame))
    cols = (frame, vid, x, d * y_abs, speed, d, length, width, height, cls.astype(np.uint8))
    return Trajectories(*(c[order] for c in cols))

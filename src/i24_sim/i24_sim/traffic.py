"""Freeway traffic from SUMO (libsumo, headless): both directions, 4 lanes each, the I-24
class mix and sizes, lane changes, and a temporary bottleneck that sends a stop-and-go wave
upstream through the cameras.

The network is one straight road per direction in SUMO's own frame, split into upstream,
bottleneck and downstream edges; SUMO's distance along it is roadway x (EB) or
``length - x`` (WB).  SUMO reports front-bumper positions; they are mapped to the
back-bottom-centre reference of the roadway boxes: ``x = front - d * length``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_msgs_py.classes import MEAN_SIZE_FT, class_from_name
from i24_sim.geometry import Site, lane_centres
from i24_sim.scenario import Scenario, ScenarioError

__all__ = ["TrafficStats", "Trajectories", "simulate_traffic", "sumo_binary"]

FT_PER_M = 1.0 / 0.3048
MPH_TO_MPS = 0.44704
_SIZE_JITTER = 0.05
_LANE_CHANGE_S = 3.0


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
                   lanes: int, speed: float) -> Path:
    a, b = split_m
    nodes = ["<nodes>"]
    edges = ["<edges>"]
    for d, y in (("eb", 0.0), ("wb", 100.0)):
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


def _write_routes(folder: Path, scenario: Scenario) -> tuple[Path, dict[str, int]]:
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
    lines.append('  <route id="eb" edges="eb_up eb_neck eb_down"/>')
    lines.append('  <route id="wb" edges="wb_up wb_neck wb_down"/>')
    for d in ("eb", "wb"):
        for cls, share in mix.items():
            rate = scenario.traffic.demand_veh_h * share / total
            lines.append(f'  <flow id="{d}_{cls.name.lower()}" type="{cls.name.lower()}" '
                         f'route="{d}" begin="0" end="{end:.1f}" vehsPerHour="{rate:.2f}" '
                         f'departLane="random" departSpeed="max" departPos="base"/>')
    lines.append("</routes>")
    path = folder / "routes.rou.xml"
    path.write_text("\n".join(lines))
    return path, type_class


def simulate_traffic(scenario: Scenario, site: Site, seed: int,
                     progress: bool = True) -> tuple[Trajectories, TrafficStats]:
    """Run SUMO for warm-up + duration at 1/fps steps; return the recorded truth."""
    import libsumo
    from libsumo import constants as tc

    cfg = scenario.traffic
    length_ft = site.x_range[1] - site.x_range[0]
    neck = (cfg.bottleneck_x_ft, cfg.bottleneck_x_ft + 300.0)
    split_m = (neck[0] / FT_PER_M, neck[1] / FT_PER_M)
    step = 1.0 / scenario.fps
    with tempfile.TemporaryDirectory(prefix="i24sim_") as tmp:
        folder = Path(tmp)
        net = _write_network(folder, length_ft / FT_PER_M, split_m, site.lanes,
                             cfg.speed_limit_mph * MPH_TO_MPS)
        routes, type_class = _write_routes(folder, scenario)
        libsumo.start(["sumo", "-n", str(net), "-r", str(routes), "--step-length", f"{step}",
                       "--seed", str(seed), "--no-step-log", "true", "--no-warnings", "true",
                       "--lanechange.duration", f"{_LANE_CHANGE_S}",
                       "--step-method.ballistic", "true", "--time-to-teleport", "-1",
                       "--collision.action", "warn", "--default.action-step-length",
                       f"{step}"])
        try:
            return _run(libsumo, tc, scenario, site, seed, type_class, length_ft, progress)
        finally:
            libsumo.close()


def _run(libsumo, tc, scenario: Scenario, site: Site, seed: int,
         type_class: dict[str, int], length_ft: float,
         progress: bool) -> tuple[Trajectories, TrafficStats]:
    cfg = scenario.traffic
    rng = np.random.default_rng(seed)
    step = 1.0 / scenario.fps
    warm = int(round(cfg.warmup_s / step))
    total = warm + scenario.n_frames
    neck_start = max(0, warm + int(round(cfg.bottleneck_start_s / step)))
    neck_end = neck_start + int(round(cfg.bottleneck_duration_s / step))
    free_speed = cfg.speed_limit_mph * MPH_TO_MPS
    edge_offset_ft = {}
    offset = 0.0
    for d in ("eb", "wb"):
        offset = 0.0
        for name in ("up", "neck", "down"):
            edge_offset_ft[f"{d}_{name}"] = offset
            offset += libsumo.lane.getLength(f"{d}_{name}_0") * FT_PER_M
    del offset
    centres = lane_centres(site.lanes, site.lane_width)
    vids: dict[str, int] = {}
    sizes: dict[int, tuple[float, float, float, int]] = {}
    rows: list[np.ndarray] = []
    collisions = teleports = lane_changes = 0
    last_lane: dict[int, int] = {}
    variables = [tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_LANE_INDEX, tc.VAR_SPEED,
                 tc.VAR_LANEPOSITION_LAT]
    for k in tqdm(range(total), desc="SUMO", unit="step", disable=not progress,
                  leave=False):
        if k in (neck_start, neck_end):
            _set_bottleneck(libsumo, site.lanes, cfg.bottleneck_lanes_closed,
                            cfg.bottleneck_speed_mph * MPH_TO_MPS if k == neck_start
                            else free_speed, closed=k == neck_start)
        libsumo.simulationStep()
        collisions += libsumo.simulation.getCollidingVehiclesNumber()
        teleports += libsumo.simulation.getStartingTeleportNumber()
        for vid in libsumo.simulation.getDepartedIDList():
            n = vids.setdefault(vid, len(vids))
            cls = type_class[libsumo.vehicle.getTypeID(vid)]
            mean = np.array(MEAN_SIZE_FT[cls]) * np.clip(
                1 + _SIZE_JITTER * rng.standard_normal(3), 0.8, 1.2)
            libsumo.vehicle.setLength(vid, mean[0] / FT_PER_M)
            libsumo.vehicle.setWidth(vid, mean[1] / FT_PER_M)
            sizes[n] = (mean[0], mean[1], mean[2], cls)
            libsumo.vehicle.subscribe(vid, variables)
        if k < warm:
            continue
        results = libsumo.vehicle.getAllSubscriptionResults()
        if not results:
            continue
        frame = k - warm
        block = np.empty((len(results), 6))
        for i, (vid, r) in enumerate(results.items()):
            road = r[tc.VAR_ROAD_ID]
            n = vids[vid]
            lane = r[tc.VAR_LANE_INDEX]
            if last_lane.get(n, lane) != lane:
                lane_changes += 1
            last_lane[n] = lane
            block[i] = (n, edge_offset_ft.get(road, np.nan) + r[tc.VAR_LANEPOSITION] * FT_PER_M,
                        lane, r[tc.VAR_LANEPOSITION_LAT] * FT_PER_M, r[tc.VAR_SPEED] * FT_PER_M,
                        1.0 if road.startswith("eb") else -1.0)
        rows.append(np.column_stack([np.full(len(block), frame), block]))
    data = np.concatenate(rows) if rows else np.zeros((0, 7))
    data = data[np.isfinite(data[:, 2])]
    return _to_trajectories(data, sizes, centres, site, length_ft), TrafficStats(
        collisions, teleports, lane_changes, len(vids))


def _set_bottleneck(libsumo, lanes: int, n_closed: int, speed: float,
                    closed: bool) -> None:
    """Close the ``n_closed`` rightmost lanes of each bottleneck edge and limit its speed."""
    for d in ("eb", "wb"):
        libsumo.edge.setMaxSpeed(f"{d}_neck", speed)
        for lane in range(min(n_closed, lanes - 1)):
            libsumo.lane.setDisallowed(f"{d}_neck_{lane}",
                                       ["passenger", "truck", "motorcycle"] if closed else [])


def _to_trajectories(data: np.ndarray, sizes: dict[int, tuple[float, float, float, int]],
                     centres: np.ndarray, site: Site, length_ft: float) -> Trajectories:
    frame, vid = data[:, 0].astype(np.int64), data[:, 1].astype(np.int64)
    dist, lane, lat, speed, d = data[:, 2], data[:, 3].astype(np.int64), data[:, 4], \
        data[:, 5], data[:, 6].astype(np.int8)
    size = np.array([sizes[int(v)] for v in np.unique(vid)])
    lookup = {int(v): i for i, v in enumerate(np.unique(vid))}
    idx = np.array([lookup[int(v)] for v in vid], dtype=np.int64)
    length, width, height, cls = size[idx, 0], size[idx, 1], size[idx, 2], size[idx, 3]
    # SUMO lane 0 is the rightmost (outermost) lane; lateral offset is positive to the left.
    lane_y = centres[site.lanes - 1 - lane]
    y_abs = lane_y - lat  # towards the median (left) reduces |y|
    front = np.where(d > 0, site.x_range[0] + dist, site.x_range[0] + length_ft - dist)
    x = front - d * length
    order = np.lexsort((vid, frame))
    cols = (frame, vid, x, d * y_abs, speed, d, length, width, height, cls.astype(np.uint8))
    return Trajectories(*(c[order] for c in cols))

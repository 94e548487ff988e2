"""Benchmark: how many cameras the live graph carries in real time (figures and a plot).

For N cameras of the built-in road (3 per pole, ``i24_sim.camera_load``) it starts the
graph's nodes (homography server, roadway projector, tracker) with ``i24-launch``, either
one process per node (``processes``) or all in one (``compose``); a load generator process
publishes every camera's ImageBoxes (~20 boxes) at 10 fps, stamped with the current time,
for ``--seconds``.  It reports, per mode and N:

- loss: camera frames that did not reach the tracker (its ``messages_in``), plus the
  messages it dropped as late, and track steps missing (one per frame stamp).  Counted from
  after a handshake (single frames until one arrives whole at projector and tracker): before
  every link of the graph is matched a volatile topic delivers nothing, and that discovery
  time (seconds on a loaded machine) is not the graph's loss;
- latency from frame stamp to track publication, p50 / p99 (received by this process);
- CPU per graph process over the run (% of one core, from ``/proc``) and the generator's
  own CPU, reported apart.

Target (issue 16): 294 cameras, zero loss, p99 <= 250 ms, sustained 60 s on 2 cores.

    .venv/bin/python bench/bench_graph.py --cameras 24 96 192 294 --seconds 60 \\
        --modes processes compose --plot out/bench_graph.png --json out/bench_graph.json
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

BIN = Path(sys.executable).parent
FPS = 10.0
BOXES = 20
BATCH_TOPIC = "/i24/boxes_image_batch"
MODES = ("processes", "compose")
_TAIL_S = 15.0         # after the last frame: the longest wait for the graph to drain
_READY_TIMEOUT_S = 90.0
_SETTLED_REPORTS = 2   # tracker diagnostics with unchanged counters after the handshake
_FLOW = ("roadway_projector.messages_out", "tracker.messages_in")   # one per camera frame
_COUNTERS = tuple(k.split(".") for k in (*_FLOW, "tracker.dropped_late"))
_TICK = os.sysconf("SC_CLK_TCK")


@dataclass
class Result:
    mode: str
    cameras: int
    frames: int
    sent: int
    lost: int                      # camera frames that did not reach the tracker
    lost_upstream: int             # of them, those the projector did not publish
    late: int
    steps_missing: int
    p50_ms: float
    p99_ms: float
    cpu: dict[str, float]          # graph process (executable) -> % of one core over the run
    generator_cpu: float           # % of one core
    diagnostics: dict[str, dict[str, str]]   # each node's last /diagnostics (cumulative,
    #                                          the handshake's frames included)
    #: (K, 2): each track message's receive time (s, time.monotonic) and latency (ms)
    samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)

    @property
    def holds(self) -> bool:
        return self.lost == 0 and self.late == 0 and self.steps_missing == 0 and \
            self.p99_ms <= 250.0


# -- the graph -------------------------------------------------------------------------

def batch_topics(n_cameras: int, group: int) -> list[str]:
    """The ImageBoxesBatch topics of generators of ``group`` cameras each (none for 0)."""
    return [f"{BATCH_TOPIC}/g{k}" for k in range(-(-n_cameras // group))] if group else []


def write_launch(folder: Path, cameras: list[str], executor: str, window_s: float,
                 group: int) -> Path:
    """A launch file of the graph's nodes for ``cameras`` (calibration in folder/cal)."""
    cal = folder / "cal"
    topics = batch_topics(len(cameras), group)
    multi = (f"        - {{name: multi_camera_topics, value: [{', '.join(topics)}]}}\n"
             if topics else "")
    text = f"""launch:
  - node:
      exec: i24-homography-server
      name: homography_server
      param:
        - {{name: calibration, value: {cal}}}
        - {{name: executor, value: {executor}}}
  - node:
      exec: i24-roadway-projector
      name: roadway_projector
      param:
        - {{name: calibration, value: {cal}}}
        - {{name: cameras, value: [{', '.join(cameras)}]}}
{multi}        - {{name: executor, value: {executor}}}
  - node:
      exec: i24-tracker
      name: tracker
      param:
        - {{name: expected_cameras, value: {len(cameras)}}}
        - {{name: latency_window_s, value: {window_s}}}
        - {{name: executor, value: {executor}}}
"""
    path = folder / "graph.launch.yaml"
    path.write_text(text)
    return path


def descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def cpu_seconds(pids: list[int]) -> dict[int, float]:
    """utime + stime (s) of each live process."""
    out = {}
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            out[pid] = (int(fields[11]) + int(fields[12])) / _TICK
        except (OSError, IndexError, ValueError):
            pass
    return out


def process_name(pid: int) -> str:
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return str(pid)
    names = [Path(a.decode()).name for a in argv if a.decode().startswith(str(BIN))]
    return names[-1] if names else Path(argv[0].decode()).name


# -- the load generator ------------------------------------------------------------------

def generate(folder: Path, seconds: float, warmup_s: float, group: int) -> None:
    """The generator process: the handshake (``_probe_on_request``), then publish every
    camera's frame at FPS (raw CDR, stamp patched) for ``warmup_s``, print ``start <stamp
    ns>``, go on for ``seconds``, print one JSON line with what it sent (warm-up included)
    and its CPU (without).  ``group`` > 0: one
    ImageBoxesBatch per ``group`` cameras and frame instead (a multi-camera detector)."""
    import rclpy
    from rclpy.duration import Duration

    from i24_msgs.msg import ImageBoxes, ImageBoxesBatch
    from i24_msgs_py.cdr import encode_image_boxes_columns
    from i24_msgs_py.nodes.executors import make_executor
    from i24_msgs_py.topics import QosKind, boxes_topic, qos_profile

    load = np.load(folder / "frames.npz")
    cams = sorted(k for k in load.files if k != "classes")
    classes = load["classes"]
    rclpy.init()
    node = rclpy.create_node("bench_graph_generator")
    qos = qos_profile(QosKind.STREAM)
    conf = np.full(len(classes), 0.9)
    if group:
        groups = [cams[k:k + group] for k in range(0, len(cams), group)]
        pubs = [node.create_publisher(ImageBoxesBatch, t, qos)
                for t in batch_topics(len(cams), group)]
        frames = [_Batch(g, np.concatenate([load[c] for c in g]), np.tile(classes, len(g)),
                         np.tile(conf, len(g))) for g in groups]
    else:
        pubs = [node.create_publisher(ImageBoxes, boxes_topic(c), qos) for c in cams]
        frames = [_Frame(encode_image_boxes_columns(0, c, load[c], classes, conf))
                  for c in cams]
    executor = make_executor("events")
    executor.add_node(node)
    deadline = time.monotonic() + _READY_TIMEOUT_S
    while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs):
        executor.spin_once(timeout_sec=0.05)
    _probe_on_request(pubs, frames)
    warm, total = int(round(warmup_s * FPS)), int(round((warmup_s + seconds) * FPS))
    start, sent = time.monotonic(), 0
    for k in range(total):
        wait = start + k / FPS - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        stamp = time.time_ns()
        if k == warm:
            print(f"start {stamp}", flush=True)
            cpu0, t0 = time.process_time(), time.monotonic()
        for pub, frame in zip(pubs, frames, strict=True):
            pub.publish(frame.at(stamp))
            sent += frame.cameras
    cpu = 100.0 * (time.process_time() - cpu0) / (time.monotonic() - t0)
    # a reliable writer destroyed before its readers acknowledged loses what is in flight
    # (the last frame, on a loaded machine)
    unacked = sum(not pub.wait_for_all_acked(Duration(seconds=_TAIL_S)) for pub in pubs)
    if unacked:
        print(f"generator: {unacked} topics not acknowledged in {_TAIL_S} s", file=sys.stderr)
    print(json.dumps({"sent": sent, "frames": total - warm, "cpu": cpu}), flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()


def _probe_on_request(pubs: list, frames: list) -> None:
    """The handshake: one frame of every camera (stamped now) per ``probe`` line on stdin,
    until a ``start`` line."""
    while (told := sys.stdin.readline().strip()) != "start":
        if not told:
            raise SystemExit("generator: stdin closed before start")
        stamp = time.time_ns()
        for pub, frame in zip(pubs, frames, strict=True):
            pub.publish(frame.at(stamp))


class _Frame:
    """One camera's pre-encoded ImageBoxes; only the stamp changes."""

    cameras = 1

    def __init__(self, data: bytes) -> None:
        self.data = bytearray(data)

    def at(self, stamp_ns: int) -> bytes:
        struct.pack_into("<iI", self.data, 4, *divmod(stamp_ns, 1_000_000_000))
        return bytes(self.data)


class _Batch:
    """Several cameras' frames as one ImageBoxesBatch, encoded per stamp."""

    def __init__(self, cams: list[str], corners: np.ndarray, classes: np.ndarray,
                 conf: np.ndarray) -> None:
        self.cams, self.corners, self.classes, self.conf = cams, corners, classes, conf
        self.cameras = len(cams)
        self.counts = np.full(len(cams), len(classes) // len(cams))

    def at(self, stamp_ns: int) -> bytes:
        from i24_msgs_py.cdr import encode_image_boxes_batch

        return encode_image_boxes_batch(stamp_ns, self.cams, np.full(self.cameras, stamp_ns),
                                        self.counts, self.corners, self.classes, self.conf)


# -- one run ---------------------------------------------------------------------------

class Sink:
    """Receives /i24/tracks (raw: only the stamp is read) and /diagnostics."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray

        from i24_msgs.msg import Tracks
        from i24_msgs_py.nodes.executors import make_executor
        from i24_msgs_py.topics import DIAGNOSTICS_TOPIC, TRACKS_TOPIC, QosKind, qos_profile

        rclpy.init()
        self.node = rclpy.create_node("bench_graph_sink")
        self.latencies: list[float] = []
        self.received: list[float] = []   # time.monotonic() of each latency
        self.since_ns = 2**63 - 1     # tracks stamped earlier (the warm-up) are not counted
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.tracker_reports = 0      # tracker diagnostics received
        self.node.create_subscription(Tracks, TRACKS_TOPIC, self.on_tracks,
                                      qos_profile(QosKind.STREAM), raw=True)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diag, 100)
        self.executor = make_executor("events")
        self.executor.add_node(self.node)

    def on_tracks(self, data: bytes) -> None:
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        stamp = sec * 1_000_000_000 + nanosec
        if stamp < self.since_ns:
            return
        self.latencies.append((time.time_ns() - stamp) / 1e6)
        self.received.append(time.monotonic())
        if os.environ.get("BENCH_GRAPH_DEBUG"):
            print(f"{time.monotonic():.2f} {self.latencies[-1]:.0f}", file=sys.stderr)

    def on_diag(self, msg) -> None:
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}
            self.tracker_reports += status.name == "tracker"

    def count(self, node: str, key: str) -> int:
        return int(self.diagnostics.get(node, {}).get(key, 0))

    def counters(self) -> dict[str, int]:
        return {f"{node}.{key}": self.count(node, key) for node, key in _COUNTERS}

    def settled(self, deadline: float) -> dict[str, int]:
        """The counters, once they held over ``_SETTLED_REPORTS`` tracker diagnostics."""
        counts: dict[str, int] = {}
        same = 0
        while same < _SETTLED_REPORTS:
            seen = self.tracker_reports
            while self.tracker_reports == seen:
                if time.monotonic() > deadline:
                    raise RuntimeError("the graph's counters did not settle (no diagnostics?)")
                self.spin_for(0.1)
            now = self.counters()
            same, counts = (same + 1 if now == counts else 0), now
        return counts

    def handshake(self, gen: subprocess.Popen, n_cameras: int) -> dict[str, int]:
        """Ask the generator for one frame of every camera at a time until the counters,
        settled, grew by exactly ``n_cameras`` at both projector and tracker: every link of
        the graph is matched.  Returns the counters then, the baseline of the run's."""
        deadline = time.monotonic() + _READY_TIMEOUT_S
        before = self.settled(deadline)
        while True:
            if gen.poll() is not None:
                raise RuntimeError("the generator ended during the handshake")
            gen.stdin.write("probe\n")
            gen.stdin.flush()
            after = self.settled(deadline)
            if os.environ.get("BENCH_GRAPH_DEBUG"):
                print(f"handshake: {before} -> {after}", file=sys.stderr)
            if all(after[k] - before[k] == n_cameras for k in _FLOW):
                return after
            before = after

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def drain(self, base: dict[str, int], sent: int, frames: int) -> None:
        """Spin until the projector and the tracker report ``sent`` messages more than
        ``base`` and every step came (at most ``_TAIL_S``): a loaded machine delays the last
        diagnostics, not the verdict."""
        end = time.monotonic() + _TAIL_S
        while time.monotonic() < end:
            self.spin_for(0.1)
            now = self.counters()
            if all(now[k] - base[k] >= sent for k in _FLOW) and len(self.latencies) >= frames:
                self.spin_for(0.2)
                return

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown()


def run(mode: str, n_cameras: int, seconds: float, warmup_s: float, executor: str,
        window_s: float, group: int = 0, beside: Any = None) -> Result:
    """One measurement; ``beside``: an object whose ``start()`` runs once the graph is up
    and ``stop()`` once the load is over (bench_web.py: the live page open)."""
    from i24_sim.camera_load import camera_load

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        load = camera_load(n_cameras, BOXES)
        load.calibration.save(folder / "cal")
        np.savez(folder / "frames.npz", classes=load.classes, **load.corners)
        launch = write_launch(folder, load.camera_ids, executor, window_s, group)
        cmd = [str(BIN / "i24-launch"), str(launch)]
        if mode == "compose":
            cmd += ["--compose", "--executor", executor]
        graph = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        sink = Sink()
        gen = None
        try:
            deadline = time.monotonic() + _READY_TIMEOUT_S
            while sink.node.count_publishers("/i24/tracks") == 0:
                if time.monotonic() > deadline or graph.poll() is not None:
                    raise RuntimeError(f"graph not up: {graph.stderr.read().decode()[-2000:]}")
                sink.spin_for(0.1)
            if beside is not None:
                beside.start()
            gen = subprocess.Popen([sys.executable, __file__, "--generate", str(folder),
                                    "--seconds", str(seconds), "--warmup", str(warmup_s),
                                    "--batch-cameras", str(group)],
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
            base = sink.handshake(gen, n_cameras)
            gen.stdin.write("start\n")
            gen.stdin.flush()
            line = ""
            while not line.startswith("start"):
                if gen.poll() is not None:
                    raise RuntimeError("generator failed before starting")
                line = gen.stdout.readline().strip()
            sink.since_ns = int(line.split()[1])
            pids = descendants(graph.pid)
            names = {pid: process_name(pid) for pid in pids}
            cpu0, t0 = cpu_seconds(pids), time.monotonic()
            while gen.poll() is None:
                sink.spin_for(0.1)
            cpu1, wall = cpu_seconds(pids), time.monotonic() - t0
            if beside is not None:
                beside.stop()
            report = json.loads(gen.stdout.read().strip().splitlines()[-1])
            sink.drain(base, report["sent"], report["frames"])
        finally:
            if gen is not None and gen.poll() is None:
                gen.kill()
            graph.send_signal(2)
            try:
                graph.wait(timeout=30)
            except subprocess.TimeoutExpired:
                graph.kill()
        sink.close()
    cpu = {}
    for pid, used in cpu1.items():
        share = 100.0 * (used - cpu0.get(pid, 0.0)) / wall
        cpu[names[pid]] = round(cpu.get(names[pid], 0.0) + share, 1)
    got = {k: v - base[k] for k, v in sink.counters().items()}
    lat = np.array(sink.latencies) if sink.latencies else np.array([np.nan])
    return Result(mode, n_cameras, report["frames"], report["sent"],
                  report["sent"] - got["tracker.messages_in"],
                  report["sent"] - got["roadway_projector.messages_out"],
                  got["tracker.dropped_late"],
                  max(0, report["frames"] - len(sink.latencies)),
                  float(np.percentile(lat, 50)), float(np.percentile(lat, 99)), cpu,
                  round(report["cpu"], 1), sink.diagnostics,
                  np.column_stack([sink.received, sink.latencies]).reshape(-1, 2))


def plot(results: list[Result], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for k, mode in enumerate(dict.fromkeys(r.mode for r in results)):
        rows = [r for r in results if r.mode == mode]
        x = [r.cameras for r in rows]
        ax.plot(x, [r.p99_ms for r in rows], "o-", color=f"C{k}", label=f"{mode} p99")
        ax.plot(x, [r.p50_ms for r in rows], "o--", color=f"C{k}", alpha=0.5,
                label=f"{mode} p50")
    ax.axhline(250, color="grey", lw=0.8, ls=":", label="target p99")
    ax.set_xlabel("cameras at 10 Hz (20 boxes a frame)")
    ax.set_ylabel("frame stamp -> tracks (ms)")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title("live graph latency on this machine")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cameras", type=int, nargs="+", default=[24, 96, 192, 294])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--warmup", type=float, default=3.0,
                        help="seconds of load before the measurement (lost messages of the "
                        "warm-up still count)")
    parser.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    parser.add_argument("--executor", default="events", choices=("events", "single", "multi"))
    parser.add_argument("--window", type=float, default=0.5,
                        help="the tracker's latency_window_s (graph.launch.yaml's 0.5)")
    parser.add_argument("--batch-cameras", type=int, default=0,
                        help="publish one ImageBoxesBatch per this many cameras (a "
                        "multi-camera detector process) instead of per-camera messages")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--plot", type=Path)
    parser.add_argument("--generate", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    from i24_msgs_py.env import configure_ros_environment

    configure_ros_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "78")
    if args.generate:
        generate(args.generate, args.seconds, args.warmup, args.batch_cameras)
        return
    print(f"{'mode':>9} | {'cameras':>7} | {'sent':>7} | {'lost':>5} | {'late':>4} | "
          f"{'p50 ms':>7} | {'p99 ms':>7} | {'gen %':>5} | graph CPU % of a core", flush=True)
    results = []
    for mode in args.modes:
        for n in args.cameras:
            r = run(mode, n, args.seconds, args.warmup, args.executor, args.window,
                    args.batch_cameras)
            results.append(r)
            cpu = ", ".join(f"{k} {v:.0f}" for k, v in sorted(r.cpu.items()))
            print(f"{mode:>9} | {n:>7} | {r.sent:>7} | {r.lost + r.steps_missing:>5} | "
                  f"{r.late:>4} | {r.p50_ms:>7.1f} | {r.p99_ms:>7.1f} | "
                  f"{r.generator_cpu:>5.0f} | {cpu}", flush=True)
    for mode in args.modes:
        best = max([r.cameras for r in results if r.mode == mode and r.holds], default=0)
        print(f"{mode}: most cameras with zero loss and p99 <= 250 ms: {best} (target 294)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([{k: v for k, v in asdict(r).items() if k != "samples"}
                                        | {"holds": r.holds} for r in results],
                                        indent=1))
    if args.plot:
        plot(results, args.plot)


if __name__ == "__main__":
    main()

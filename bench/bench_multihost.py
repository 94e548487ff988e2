"""Benchmark: the graph on four hosts against the same graph on one (figures and a plot).

The default scenario's detections (12 cameras, no frames) go through the sharded graph of
``deploy/default-4-hosts.yaml`` (two camera hosts with 6 cameras each, a tracker shard on
each of two tracker hosts, the merger and the recorder on the second), each host a network
namespace of this machine (:mod:`i24_deploy.rehearsal`; Fast DDS over UDP between them),
and through the same nodes on one host (one namespace, Fast DDS's default transports).  Per
run it reports:

- loss: camera frames published by the players that the recorder (on the merging host) did
  not get on ``/i24/roadway/boxes``, and merged track steps missing;
- latency p50 / p99 from a stamp's last camera's roadway boxes reaching the merging host to
  its merged tracks there (both stamped on arrival by the recorder; one machine, one clock),
  after the first ``WARMUP_S`` (the trackers learn the camera count in their first stamps,
  released by the latency window until then), and the spread between a stamp's first and
  last camera's boxes (the players' skew: one player per camera host);
- CPU of each host's graph processes (% of one core over the play) and, for the camera
  hosts, the cameras one core carries at that rate (the 6 cameras / the cores they use);
- the merger's hand-offs.

Figures are medians over ``--runs``.  All "hosts" share this machine's two cores, so the
four-host figures carry the whole graph's load on the same cores as the one-host ones: what
they show is the cost of the network hops and UDP transport, not the gain of more machines.

    .venv/bin/python bench/bench_multihost.py --seconds 30 --runs 3 \\
        --plot docs/figures/multihost.png --json out/bench_multihost.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from i24_deploy.netns import NamespaceNetwork, unavailable_reason
from i24_deploy.rehearsal import Rehearsal, with_addresses
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cdr import decode_roadway_boxes, decode_tracks

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "deploy" / "default-4-hosts.yaml"
CONFIGS = ("one host", "four hosts")
WARMUP_S = 2.0


@dataclass
class Result:
    config: str
    published: int
    lost_boxes: int
    steps: int
    missing_steps: int
    latency_p50_ms: float
    latency_p99_ms: float
    spread_p50_ms: float
    cpu_pct: dict[str, float] = field(default_factory=dict)
    cameras_per_core: dict[str, float] = field(default_factory=dict)
    links: int = 0


def _document(config: str, bag: Path, out: Path, domain: int) -> dict[str, Any]:
    doc = yaml.safe_load(EXAMPLE.read_text())
    doc["ros"]["domain_id"] = domain
    doc["graph"]["calibration"] = str(bag / "calibration")
    doc["hosts"]["trk2"]["record"] = str(out)
    if config == "four hosts":
        doc["ros"]["environment"] = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
        return doc
    hosts = doc["hosts"]
    doc["ros"] = {"domain_id": domain, "discovery": "localhost"}
    doc["hosts"] = {"solo": {"cameras": hosts["cam1"]["cameras"] + hosts["cam2"]["cameras"],
                             "shards": ["lo", "hi"], "merger": True, "record": str(out)}}
    return doc


def _latencies_ms(out: Path) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(latency per merged stamp after the warm-up, spread of each stamp's boxes, roadway box
    messages, merged steps) from the recording."""
    arrivals: dict[int, list[int]] = {}
    tracks: dict[int, int] = {}
    boxes = 0
    for raw in BagReader(out).messages(["/i24/roadway/boxes", "/i24/tracks"]):
        if raw.topic == "/i24/roadway/boxes":
            boxes += 1
            stamp = int(decode_roadway_boxes(raw.data).stamp_ns)
            arrivals.setdefault(stamp, []).append(raw.log_time_ns)
        else:
            tracks[int(decode_tracks(raw.data).stamp_ns)] = raw.log_time_ns
    start = min(tracks) + WARMUP_S * 1e9
    steady = [s for s in tracks if s >= start and s in arrivals]
    lat = np.array([(tracks[s] - max(arrivals[s])) / 1e6 for s in steady])
    spread = np.array([(max(arrivals[s]) - min(arrivals[s])) / 1e6 for s in steady])
    return lat, spread, boxes, len(tracks)


def _merger_links(out: Path) -> int:
    links = 0
    for _, d in BagReader(out).read(["/diagnostics"]):
        for s in d.status:
            if s.name == "track_merger":
                links = max([links, *(int(kv.value) for kv in s.values if kv.key == "links")])
    return links


def run_once(config: str, bag: Path, seconds: float, domain: int) -> Result:
    frames = int(seconds * 10)
    with tempfile.TemporaryDirectory(prefix="i24-bench-multihost-") as tmp:
        out = Path(tmp) / "tracks"
        doc = _document(config, bag, out, domain)
        with NamespaceNetwork(list(doc["hosts"])) as net:
            path = Path(tmp) / "deployment.yaml"
            path.write_text(yaml.safe_dump(with_addresses(doc, net), sort_keys=False))
            rehearsal = Rehearsal(path, net)
            try:
                rehearsal.start()
                players = rehearsal.play(bag, "--duration", str(seconds), start_in_s=3.0)
                cpu0 = {h: rehearsal.cpu_seconds(h) for h in doc["hosts"]}
                t0 = time.monotonic()
                time.sleep(3.0 + seconds)
                cpu = {h: rehearsal.cpu_seconds(h) - cpu0[h] for h in doc["hosts"]}
                wall = time.monotonic() - t0 - 3.0
                published = rehearsal.finish(players)
            finally:
                stopped = rehearsal.stop()
        bad = {h: c for h, (c, _) in stopped.items() if c != 0}
        if bad:
            raise SystemExit(f"hosts exited non-zero: {bad}")
        lat, spread, boxes, steps = _latencies_ms(out)
        cams = {h: len(b.get("cameras", [])) for h, b in doc["hosts"].items()}
        return Result(
            config, published, published - boxes, steps, max(0, frames - steps),
            float(np.percentile(lat, 50)), float(np.percentile(lat, 99)),
            float(np.percentile(spread, 50)),
            {h: round(100 * c / wall, 1) for h, c in cpu.items()},
            {h: round(cams[h] / (c / wall), 1) for h, c in cpu.items() if cams[h] and c > 0},
            _merger_links(out))


def _ensure_bag(path: Path) -> Path:
    if (path / "manifest.json").exists():
        return path
    from i24_sim.generate import generate
    from i24_sim.scenario import load_scenario

    print(f"generating the default scenario's detections into {path} ...", flush=True)
    generate(load_scenario(REPO / "scenarios" / "default.yaml", render={"enabled": False}),
             0, path, progress=True)
    return path


def _plot(results: list[Result], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_lat, ax_cpu) = plt.subplots(1, 2, figsize=(11, 4))
    at, ticks = 0, []
    for k, config in enumerate(CONFIGS):
        rs = [r for r in results if r.config == config]
        for j, (key, label) in enumerate((("latency_p50_ms", "p50"), ("latency_p99_ms", "p99"))):
            values = [getattr(r, key) for r in rs]
            ax_lat.bar(k * 3 + j, statistics.median(values), color=f"C{j}",
                       label=label if k == 0 else None)
            ax_lat.plot([k * 3 + j] * len(values), values, "k.", ms=4)
        hosts = list(rs[0].cpu_pct)
        for j, host in enumerate(hosts):
            ax_cpu.bar(at + j, statistics.median(r.cpu_pct[host] for r in rs),
                       color="C2" if "cam" in host or host == "solo" else "C3")
            ax_cpu.text(at + j, 1, host, rotation=90, ha="center", va="bottom", fontsize=8)
        ticks.append(at + (len(hosts) - 1) / 2)
        at += len(hosts) + 1
    ax_lat.set_xticks([0.5, 3.5], CONFIGS)
    ax_lat.set_ylabel("ms: a stamp's last boxes -> its merged tracks")
    ax_lat.set_title("latency (bars: median of runs, dots: runs)")
    ax_lat.legend()
    ax_cpu.set_xticks(ticks, CONFIGS)
    ax_cpu.set_ylabel("% of one core (graph processes)")
    ax_cpu.set_title("CPU per host, 12 cameras at 10 Hz")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bag", type=Path, default=REPO / "bags" / "multihost_default")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--domain", type=int, default=61)
    parser.add_argument("--plot", type=Path)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--replot", type=Path, metavar="JSON",
                        help="only draw --plot from an earlier run's --json")
    args = parser.parse_args()
    if args.replot:
        runs = json.loads(args.replot.read_text())["runs"]
        _plot([Result(**r) for r in runs], args.plot or Path("multihost.png"))
        return 0
    reason = unavailable_reason()
    if reason:
        raise SystemExit(f"bench_multihost: {reason}")
    bag = _ensure_bag(args.bag)
    results = []
    for k in range(args.runs):
        for config in CONFIGS:
            r = run_once(config, bag, args.seconds, args.domain + k)
            results.append(r)
            print(f"run {k + 1} {config}: lost {r.lost_boxes}/{r.published} box messages, "
                  f"{r.missing_steps} steps missing, latency p50 {r.latency_p50_ms:.1f} ms "
                  f"p99 {r.latency_p99_ms:.1f} ms (boxes spread {r.spread_p50_ms:.1f} ms), "
                  f"CPU {r.cpu_pct}, cameras/core {r.cameras_per_core}, hand-offs {r.links}",
                  flush=True)
    print("\nmedians over runs")
    print(f"{'config':12} {'lost':>5} {'p50 ms':>7} {'p99 ms':>7}  cameras per core (camera hosts)")
    medians = {}
    for config in CONFIGS:
        rs = [r for r in results if r.config == config]
        m = {key: statistics.median(getattr(r, key) for r in rs)
             for key in ("lost_boxes", "latency_p50_ms", "latency_p99_ms")}
        per_core = {h: statistics.median(r.cameras_per_core[h] for r in rs)
                    for h in rs[0].cameras_per_core}
        medians[config] = {**m, "cameras_per_core": per_core}
        print(f"{config:12} {m['lost_boxes']:>5.0f} {m['latency_p50_ms']:>7.1f} "
              f"{m['latency_p99_ms']:>7.1f}  {per_core}")
    ratio = medians["four hosts"]["latency_p99_ms"] / medians["one host"]["latency_p99_ms"]
    print(f"p99 four hosts / one host: {ratio:.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"runs": [asdict(r) for r in results],
                                         "medians": medians}, indent=1))
    if args.plot:
        _plot(results, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark: the instrument hour, stage by stage (issue #15): time and peak memory of
``i24-sim scenarios/instrument.yaml`` (whole corridor, detections only), ``i24-track``
(bytetrack_l2, end to end) and ``i24-eval`` (streamed), on the scenario cut to
``--minutes`` (or on an existing ``--bag``), with the projection to the hour.

Each stage runs as its own process tree; peak memory is the largest summed RSS of the tree
(SUMO and detection workers included), sampled every 0.2 s from /proc.  The projection to
the hour scales by duration (generation also pays SUMO's 5-minute warm-up once; traffic
grows denser as the morning peak builds, so a short slice under-estimates the hour).
Targets (issue #15): sim <= 20 min and <= 4 GB, track <= 10 min (>= 200k det/s) and
<= 4 GB, eval <= 20 s and <= 2 GB for the hour.

    .venv/bin/python bench/bench_instrument.py [--minutes 10] [--out DIR] [--bag BAG]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
_PAGE_KB = os.sysconf("SC_PAGE_SIZE") // 1024


def _tree_rss_kb(root: int) -> int:
    """Summed resident memory (kB) of ``root`` and all its descendants."""
    parents: dict[int, int] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            parents[int(entry)] = int(fields[1])
            rss[int(entry)] = int(fields[21]) * _PAGE_KB
        except (OSError, ValueError, IndexError):
            continue
    total, todo, seen = 0, [root], set()
    while todo:
        pid = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        total += rss.get(pid, 0)
        todo += [p for p, pp in parents.items() if pp == pid]
    return total


def run_stage(name: str, cmd: list[str]) -> dict[str, float]:
    """Run ``cmd``; its wall seconds and the process tree's peak RSS (GiB)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=ROOT)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _tree_rss_kb(proc.pid))
        time.sleep(0.2)
    out = proc.stdout.read() if proc.stdout else ""
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.exit(f"{name} failed ({proc.returncode}):\n{out[-3000:]}")
    last = [line for line in out.splitlines() if line.strip()][-2:]
    print(f"  {name}: {seconds:.1f} s, peak RSS {peak / 2**20:.2f} GiB | {' | '.join(last)}")
    return {"seconds": seconds, "rss_gib": peak / 2**20}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--out", type=Path, help="working folder (default: a temporary one)")
    p.add_argument("--bag", type=Path, help="an instrument bag made already (skips i24-sim)")
    args = p.parse_args()
    work = args.out or Path(tempfile.mkdtemp(prefix="bench_instrument_"))
    work.mkdir(parents=True, exist_ok=True)
    bag = args.bag or work / "bag"
    stages = {}
    print(f"instrument scenario, {args.minutes:g} min, working in {work}:")
    if args.bag is None:
        stages["sim"] = run_stage("i24-sim", [
            str(BIN / "i24-sim"), str(ROOT / "scenarios" / "instrument.yaml"), "--duration",
            str(args.minutes * 60), "--out", str(bag), "--quiet"])
    manifest = json.loads((bag / "manifest.json").read_text())
    counts = manifest["counts"]
    minutes = manifest["scenario"]["duration_s"] / 60.0
    stages["track"] = run_stage("i24-track", [
        str(BIN / "i24-track"), str(bag), "--out", str(work / "tracks"), "--quiet",
        "--plots", str(work / "figures")])
    stages["eval"] = run_stage("i24-eval", [
        str(BIN / "i24-eval"), str(work / "tracks"), "--truth", str(bag), "--json",
        str(work / "eval.json")])
    scores = json.loads((work / "eval.json").read_text())
    per_cam_hour = counts["detections"] / counts["cameras"] / (minutes / 60.0)
    scale = 60.0 / minutes
    print(f"\n{counts['cameras']} cameras x {minutes:g} min: {counts['detections']:,} "
          f"detections = {per_cam_hour:,.0f} per camera-hour (instrument: 528,925, "
          f"ratio {per_cam_hour / 528_925:.2f}); HOTA {scores['hota']:.3f}")
    print("| stage | seconds | peak RSS GiB | projected to the hour (s) | target |")
    print("|---|---|---|---|---|")
    targets = {"sim": "<= 1200 s, <= 4 GiB", "track": "<= 600 s, <= 4 GiB",
               "eval": "<= 20 s, <= 2 GiB"}
    for name, s in stages.items():
        print(f"| {name} | {s['seconds']:.1f} | {s['rss_gib']:.2f} | "
              f"{s['seconds'] * scale:.0f} | {targets[name]} |")
    rate = counts["detections"] / stages["track"]["seconds"]
    print(f"i24-track end to end: {rate:,.0f} detections/s (target >= 200,000)")
    (work / "bench_instrument.json").write_text(json.dumps(
        {"minutes": minutes, "counts": counts, "stages": stages, "scores": scores,
         "per_camera_hour": per_cam_hour, "track_det_per_s": rate}, indent=1))


if __name__ == "__main__":
    main()

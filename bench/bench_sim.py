"""Benchmark: scenario generation time per camera-minute and rendered frames/s (figures).

Generates the default scenario shortened to ``--duration`` seconds, ``--runs`` times, and
prints the medians of: total seconds per camera-minute, SUMO seconds, and camera frames per
second of the frame stage (projection, occlusion, simulated detections, render, JPEG, bag).
Issue 4's budget: the 60 s default (12 cameras) in under 2 minutes.

    .venv/bin/python bench/bench_sim.py [--duration 10] [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from i24_sim.generate import generate
from i24_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    scenario = load_scenario(ROOT / "scenarios" / "default.yaml", duration_s=args.duration)
    per_cam_min, sumo, fps, fixed = [], [], [], []
    for run in range(args.runs):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            result = generate(scenario, run, Path(tmp) / "bag", progress=False)
            total = time.perf_counter() - t0
        cam_minutes = result.cameras * args.duration / 60.0
        per_cam_min.append(total / cam_minutes)
        sumo.append(result.seconds["traffic"])
        fps.append(result.frames * result.cameras / result.seconds["frames"])
        fixed.append(result.seconds["geometry"] + result.seconds["textures"])
    print(f"default scenario, {args.duration:.0f} s x 12 cameras, median of {args.runs} runs:")
    print(f"  generation: {statistics.median(per_cam_min):.2f} s per camera-minute "
          "(includes the fixed costs below)")
    print(f"  fixed: geometry + textures {statistics.median(fixed):.1f} s; SUMO incl. its "
          f"{scenario.traffic.warmup_s:.0f} s warm-up {statistics.median(sumo):.1f} s")
    print(f"  frame stage: {statistics.median(fps):.0f} camera frames/s (projection, occlusion, "
          "detections, render, JPEG, bag)")

if __name__ == "__main__":
    main()

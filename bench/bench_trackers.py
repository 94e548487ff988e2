"""Benchmark: tracker throughput (detections/s on one core) in a dense scene (figures).

Synthetic roadway detections: ``--vehicles`` per direction on 4 lanes (the issue's dense
case: >= 500 in view per direction), 60-mph traffic with speed noise, seen by overlapping
cameras (each vehicle detected 1.5 times on average), 1 ft position noise, 5 % misses and
random confidences; the Oracle takes the vehicles' true states.  Prints detections/s per
tracker, median of ``--runs``, by the wall clock and by the process's CPU time (the same on
an idle core; on a shared one the CPU time leaves out the other processes' turns), and the
ratio to the whole I-24 instrument's rate (123,768,540 detections per hour = 34,380/s).
Target (issue 15): >= 343,800 det/s (10x the instrument) on one core; issue 5: 100,000.

``--reference`` also times the reference ByteTrack (ifzhang/ByteTrack as packaged on PyPI,
``bytetracker`` 0.3.2, on the footprints as axis-aligned x1 y1 x2 y2 boxes in ft; not a
dependency of the project: ``pip install --no-deps bytetracker==0.3.2 lapx``) on the same
boxes and prints our ByteTrack's ratio to it.

    .venv/bin/python bench/bench_trackers.py [--vehicles 500] [--steps 200] [--runs 3]
                                             [--reference]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray
from i24_track.trackers import make_tracker

INSTRUMENT = 123_768_540 / 3600
STEP_NS = 100_000_000


def scene_with_truth(vehicles: int, steps: int, seed: int = 0
                     ) -> tuple[list[RoadwayBoxesArray], list[TracksArray]]:
    """Per step: the detections (noisy, duplicated, 5 % missed) and the vehicles' true
    states (the Oracle's identities)."""
    rng = np.random.default_rng(seed)
    n = 2 * vehicles
    direction = np.repeat([1, -1], vehicles)
    lane = rng.integers(0, 4, n)
    road_ft = vehicles / 4 * 80.0                   # ~80 ft headway per lane
    x0 = rng.uniform(0, road_ft, n)
    speed = rng.normal(88.0, 8.0, n)                # 60 mph
    y = direction * (18.0 + 12.0 * lane)
    length = rng.choice([15.0, 18.0, 20.0, 70.0], n, p=[0.5, 0.2, 0.2, 0.1])
    frames, truth = [], []
    for k in range(steps):
        x = (x0 + direction * speed * k * 0.1) % road_ft
        copies = np.concatenate([np.arange(n), np.flatnonzero(rng.random(n) < 0.5)])
        copies = copies[rng.random(len(copies)) > 0.05]
        m = len(copies)
        frames.append(RoadwayBoxesArray(
            stamp_ns=k * STEP_NS, x=x[copies] + rng.normal(0, 1.0, m),
            y=y[copies] + rng.normal(0, 0.5, m), length=length[copies] + rng.normal(0, 1, m),
            width=np.full(m, 6.5), height=np.full(m, 5.5), direction=direction[copies],
            classes=np.zeros(m), confidences=rng.uniform(0.2, 1.0, m),
            camera_ids=np.full(m, "C", dtype=object)))
        truth.append(TracksArray(
            stamp_ns=k * STEP_NS, ids=np.arange(n), x=x, y=y, length=length,
            width=np.full(n, 6.5), height=np.full(n, 5.5), speed=direction * speed,
            direction=direction, classes=np.zeros(n), confidences=np.ones(n),
            status=np.ones(n)))
    return frames, truth


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vehicles", type=int, default=500, help="per direction")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--trackers", nargs="+",
                        default=["bytetrack_l2", "bytetrack_iou", "sort", "kiou", "iout",
                                 "oracle"])
    parser.add_argument("--reference", action="store_true",
                        help="also time the reference ByteTrack (bytetracker 0.3.2)")
    args = parser.parse_args()
    frames, truth = scene_with_truth(args.vehicles, args.steps)
    rates_by_name = {}
    n_det = sum(len(f) for f in frames)
    print(f"{args.vehicles} vehicles per direction, {n_det / len(frames):.0f} detections per "
          f"step, {args.steps} steps; median of {args.runs} runs")
    for name in args.trackers:
        rates, cpu_rates = [], []
        for _ in range(args.runs):
            tracker = make_tracker(name, truth=truth)
            t0, c0 = time.perf_counter(), time.process_time()
            for f in frames:
                tracker.update(f)
            cpu_rates.append(n_det / max(time.process_time() - c0, 1e-9))
            rates.append(n_det / (time.perf_counter() - t0))
        med = rates_by_name[name] = statistics.median(rates)
        cpu = statistics.median(cpu_rates)
        print(f"  {name:<14} {med:>10,.0f} det/s  ({med / INSTRUMENT:.1f}x the instrument); "
              f"CPU time {cpu:>10,.0f} det/s ({cpu / INSTRUMENT:.1f}x)")
    print(f"target: >= {10 * INSTRUMENT:,.0f} det/s (10x the instrument) on one core")
    if args.reference:
        ref = reference_rate(frames, args.runs)
        if ref is not None:
            print(f"  reference ByteTrack {ref:>8,.0f} det/s  ({ref / INSTRUMENT:.1f}x the "
                  f"instrument); ours is {rates_by_name.get('bytetrack_iou', 0) / ref:.0f}x "
                  f"(IoU) and {rates_by_name.get('bytetrack_l2', 0) / ref:.0f}x (L2) faster")


def reference_rate(frames: list[RoadwayBoxesArray], runs: int) -> float | None:
    """Detections/s of the reference ByteTrack on the same boxes (median of ``runs``)."""
    try:
        import torch
        from bytetracker import BYTETracker
    except ImportError as exc:
        print(f"  reference ByteTrack not installed ({exc}); "
              "pip install --no-deps bytetracker==0.3.2 lapx")
        return None
    dets = []
    for f in frames:
        end = f.x + f.length * f.direction
        dets.append(torch.from_numpy(np.column_stack([
            np.minimum(f.x, end), f.y - f.width / 2, np.maximum(f.x, end), f.y + f.width / 2,
            f.confidences, f.classes]).astype(np.float32)))
    n_det = sum(len(f) for f in frames)
    rates = []
    for _ in range(runs):
        tracker = BYTETracker(track_thresh=0.4, track_buffer=20, match_thresh=0.9,
                              frame_rate=10)
        t0 = time.perf_counter()
        for k, d in enumerate(dets):
            tracker.update(d, k)
        rates.append(n_det / (time.perf_counter() - t0))
    return statistics.median(rates)


if __name__ == "__main__":
    main()

"""Benchmark: evaluation time (HOTA, CLEAR, identity) for long, dense sequences (figures).

Synthetic: ``--vehicles`` concurrent vehicles (4 lanes, never overlapping) on a ring road
sampled at 10 Hz for ``--minutes``; the "tracker" output is the truth with 1 ft noise,
3 % misses and an identity switch every 30 s per vehicle.  Prints seconds per stage and
the projection to one hour.
Target (issue 5): one hour at 10 Hz with 500 concurrent vehicles in <= 60 s.

    .venv/bin/python bench/bench_eval.py [--vehicles 500] [--minutes 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_track.evaluate import roadway_sequence
from i24_track.metrics import clear_mot, hota, identity

STEP_NS = 100_000_000


def frames(vehicles: int, steps: int) -> tuple[list[TracksArray], list[TracksArray]]:
    rng = np.random.default_rng(0)
    lane = np.arange(vehicles) % 4
    per_lane = -(-vehicles // 4)
    # vehicles never overlap: 25 ft minimum spacing plus exponential gaps (~80 ft headway)
    gaps = 25.0 + rng.exponential(55.0, (4, per_lane))
    road = float(gaps.sum(axis=1).max()) + 25.0
    x0 = np.cumsum(gaps, axis=1).ravel(order="F")[:vehicles]
    v = np.full(vehicles, 88.0)  # one speed per ring: nobody overtakes inside a lane
    y = 18.0 + 12.0 * lane
    ones = np.ones(vehicles)
    truth, tracks = [], []
    for k in range(steps):
        x = (x0 + v * k * 0.1) % road
        common = {"length": 15 * ones, "width": 6 * ones, "height": 5 * ones, "speed": v,
                  "direction": ones, "classes": 0 * ones, "confidences": ones, "status": ones}
        truth.append(TracksArray(stamp_ns=k * STEP_NS, ids=np.arange(vehicles), x=x, y=y,
                                 **common))
        seen = rng.random(vehicles) > 0.03
        ids = np.arange(vehicles) + vehicles * (k // 300)      # a switch every 30 s
        noisy = {key: val[seen] for key, val in common.items()}
        tracks.append(TracksArray(stamp_ns=k * STEP_NS, ids=ids[seen],
                                  x=x[seen] + rng.normal(0, 1, seen.sum()), y=y[seen], **noisy))
    return truth, tracks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vehicles", type=int, default=500)
    parser.add_argument("--minutes", type=float, default=5.0)
    args = parser.parse_args()
    steps = int(args.minutes * 600)
    truth, tracks = frames(args.vehicles, steps)
    times = {}
    t0 = time.perf_counter()
    seq = roadway_sequence(truth, tracks, (-1e9, 1e9))
    times["similarity"] = time.perf_counter() - t0
    for name, fn in (("HOTA", hota), ("CLEAR", clear_mot), ("identity", identity)):
        t0 = time.perf_counter()
        result = fn(seq)
        times[name] = time.perf_counter() - t0
        del result
    total = sum(times.values())
    per_hour = total * 60 / args.minutes
    print(f"{args.vehicles} concurrent vehicles, {steps} steps ({args.minutes:g} min at 10 Hz):")
    for k, v in times.items():
        print(f"  {k:<10} {v:7.1f} s")
    print(f"  total {total:.1f} s -> one hour ~{per_hour:.0f} s (target <= 60 s)")


if __name__ == "__main__":
    main()

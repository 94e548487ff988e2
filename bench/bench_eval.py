"""Benchmark: the whole evaluation (HOTA, CLEAR, identity, recall per truth id, IDs per truth id)
of long, dense sequences, the in-memory evaluator against the streaming one (figures).

Synthetic: ``--vehicles`` concurrent vehicles (4 lanes, never overlapping) on a ring road
sampled at 10 Hz for ``--minutes``; the "tracker" output is the truth with 1 ft noise,
3 % misses and an identity switch every 30 s per vehicle.  Each evaluator runs in its own
process (``--runs`` times), so its peak RSS is its own:

* ``old``: ``evaluate_tracks(roadway_sequence(...))`` on frames in memory;
* ``new``: ``stream_scores(paired_frames(...))`` on the same frames in memory;
* ``both``: ``stream_evaluation`` (scores and trajectory errors from one reading), the same;
* ``stream``: ``stream_scores`` on frames generated step by step (nothing held), as a
  reader streaming from disk would feed it; its time includes generating the frames, whose
  time alone is ``generate``.

Prints medians of wall time, CPU time and peak RSS, the one-hour projection (linear) of the
wall time, and whether the scores are identical to ``old`` (to 1e-9); then one run of the
``--hour-evaluators`` over 60 minutes.  Targets (issue 15): one hour at 10 Hz with 500
concurrent vehicles in <= 20 s and <= 2 GB peak RSS.

    taskset -c 1 .venv/bin/python bench/bench_eval.py [--vehicles 500] [--minutes 5]
        [--runs 3] [--evaluators old,new,both,stream,generate] [--hour-evaluators stream]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from collections.abc import Iterator

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_track.evaluate import (
    evaluate_tracks,
    paired_frames,
    roadway_sequence,
    stream_evaluation,
    stream_scores,
)

STEP_NS = 100_000_000
STEPS_PER_MINUTE = 600
SWITCH_STEPS = 300           # an identity switch every 30 s
MISS_RATE = 0.03
NOISE_FT = 1.0
SCORE_TOLERANCE = 1e-9
X_RANGE = (-1e9, 1e9)


def synthetic_steps(vehicles: int, steps: int) -> Iterator[tuple[TracksArray, TracksArray]]:
    """(truth, tracks) per 0.1 s step, generated on the fly (deterministic: seed 0)."""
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
    common = {"length": 15 * ones, "width": 6 * ones, "height": 5 * ones, "speed": v,
              "direction": ones, "classes": 0 * ones, "confidences": ones, "status": ones}
    for k in range(steps):
        x = (x0 + v * k * 0.1) % road
        truth = TracksArray(stamp_ns=k * STEP_NS, ids=np.arange(vehicles), x=x, y=y, **common)
        seen = rng.random(vehicles) > MISS_RATE
        ids = np.arange(vehicles) + vehicles * (k // SWITCH_STEPS)
        noisy = {key: val[seen] for key, val in common.items()}
        yield truth, TracksArray(stamp_ns=k * STEP_NS, ids=ids[seen],
                                 x=x[seen] + rng.normal(0, NOISE_FT, seen.sum()), y=y[seen],
                                 **noisy)


def frames(vehicles: int, steps: int) -> tuple[list[TracksArray], list[TracksArray]]:
    """The whole sequence in memory: (truth frames, tracker frames)."""
    pairs = list(synthetic_steps(vehicles, steps))
    return [p[0] for p in pairs], [p[1] for p in pairs]


def _worker(evaluator: str, vehicles: int, steps: int) -> dict[str, object]:
    """One evaluation in this process: seconds (evaluation only), peak RSS, scores."""
    scores = None
    if evaluator in ("old", "new", "both"):
        truth, tracks = frames(vehicles, steps)
    t0, c0 = time.perf_counter(), time.process_time()
    if evaluator == "stream":
        scores = stream_scores(lambda: synthetic_steps(vehicles, steps), X_RANGE)
    elif evaluator == "generate":
        for _ in synthetic_steps(vehicles, steps):
            pass
    elif evaluator == "old":
        scores = evaluate_tracks(roadway_sequence(truth, tracks, X_RANGE))
    elif evaluator == "new":
        scores = stream_scores(paired_frames(truth, tracks), X_RANGE)
    else:
        scores = stream_evaluation(paired_frames(truth, tracks), X_RANGE).scores
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20   # KiB -> GiB
    return {"seconds": seconds, "cpu": cpu, "rss_gib": rss,
            "scores": None if scores is None else scores.__dict__}


def _run(evaluator: str, vehicles: int, minutes: float, runs: int) -> dict[str, object]:
    results = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, __file__, "--worker", evaluator, "--vehicles",
                              str(vehicles), "--minutes", str(minutes)],
                             capture_output=True, text=True, check=True)
        results.append(json.loads(out.stdout.strip().splitlines()[-1]))
    out = {k: float(np.median([r[k] for r in results])) for k in ("seconds", "cpu", "rss_gib")}
    out["scores"] = results[0]["scores"]
    return out


def _same(a: dict[str, float] | None, b: dict[str, float] | None) -> str:
    if a is None or b is None:
        return ""
    worst = max(abs(a[k] - b[k]) for k in a)
    return f"identical scores (max |diff| {worst:.1e})" if worst <= SCORE_TOLERANCE else \
        f"SCORES DIFFER (max |diff| {worst:.1e})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vehicles", type=int, default=500)
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--evaluators", default="old,new,both,stream,generate")
    parser.add_argument("--hour-evaluators", default="stream",
                        help="also run these over 60 minutes (once); empty: none")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    steps = int(args.minutes * STEPS_PER_MINUTE)
    if args.worker:
        print(json.dumps(_worker(args.worker, args.vehicles, steps)))
        return
    print(f"{args.vehicles} concurrent vehicles, {steps} steps ({args.minutes:g} min at 10 Hz), "
          f"medians of {args.runs} runs, one process each:")
    res = {}
    for name in filter(None, args.evaluators.split(",")):
        res[name] = r = _run(name, args.vehicles, args.minutes, args.runs)
        same = _same(res.get("old", {}).get("scores"), r["scores"]) if name != "old" else ""
        print(f"  {name:<9} {r['seconds']:6.2f} s (CPU {r['cpu']:6.2f} s)  peak RSS "
              f"{r['rss_gib']:5.2f} GiB  -> one hour ~{r['seconds'] * 60 / args.minutes:5.1f} s"
              f"  {same}")
    for name in filter(None, args.hour_evaluators.split(",")):
        r = _run(name, args.vehicles, 60.0, 1)
        print(f"  {name:<9} one hour (36000 steps, 1 run): {r['seconds']:6.2f} s (CPU "
              f"{r['cpu']:6.2f} s)  peak RSS {r['rss_gib']:5.2f} GiB")


if __name__ == "__main__":
    main()

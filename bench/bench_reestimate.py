"""Benchmark: homography re-estimation on the drift scenario against the true P(t) (issue 7),
and what it buys the tracker.

Generates ``scenarios/drift.yaml`` (2 poles x 2 cameras, 20 minutes, frames at 1 fps) into
``--bag`` if it is not there, re-estimates every camera-side with each method, writes the
drift report (tables and the PNGs of the seed's Fig. 5/12 style) to ``--out``, then tracks the
bag's detections with ByteTrack-L2 under the reference, dynamic and online homographies and
prints HOTA / MOTA / IDF1 for each.  Figures: mean Full Drift (state plane ft) per method,
seconds per stage.

    .venv/bin/python bench/bench_reestimate.py [--bag bags/drift] [--out out/reestimate]
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

from i24_calib.calibration import Calibration
from i24_calib.reestimate.metrics import TrueCameras
from i24_calib.reestimate.pipeline import METHODS, ReestimationConfig, reestimate
from i24_calib.reestimate.report import drift_curves, subdrifts, write_report
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import TRUTH_TOPIC
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_steps, run_tracker
from i24_track.eval_inputs import detections_time_range
from i24_track.scoring import score_frames
from i24_track.trackers import make_tracker
from i24_track.trajectories import to_frames

REPO = Path(__file__).resolve().parents[1]


def _track(bag: Path, cal: Calibration, records: list, truth: list, x_range) -> dict:
    frames = roadway_steps(bag, cal, homographies=records)
    tracks = to_frames(run_tracker(make_tracker("bytetrack_l2"), frames),
                       [f.stamp_ns for f in frames])
    return score_frames(truth, tracks, detections_time_range(bag), x_range).__dict__


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bag", type=Path, default=REPO / "bags" / "drift")
    parser.add_argument("--out", type=Path, default=REPO / "out" / "reestimate")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-tracking", action="store_true")
    args = parser.parse_args()
    times: dict[str, float] = {}
    if not (args.bag / "truth.npz").is_file():
        t0 = time.perf_counter()
        generate(load_scenario(REPO / "scenarios" / "drift.yaml"), args.seed, args.bag)
        times["generate"] = time.perf_counter() - t0
    cal = Calibration.load(args.bag / "calibration")
    t0 = time.perf_counter()
    series, per_side = reestimate(args.bag, cal, METHODS, ReestimationConfig())
    times["reestimate (2 passes over the frames)"] = time.perf_counter() - t0
    instants = sum(len(e.instants) for e in per_side.values())
    t0 = time.perf_counter()
    curves = drift_curves(series, cal, TrueCameras.load(args.bag))
    summary = write_report(curves, args.out)
    times["drift report"] = time.perf_counter() - t0
    print((args.out / "summary.md").read_text())
    order = [summary[m]["mean_ft"] for m in ("reference", "sift", "static", "dynamic")]
    print(f"seed's order reference > sift > static > dynamic: "
          f"{all(a > b for a, b in itertools.pairwise(order))}")
    print(f"online / dynamic: {summary['online']['mean_ft'] / summary['dynamic']['mean_ft']:.2f}"
          f" (target <= 1.5); online instants: {instants}")
    sub = subdrifts(series, cal, {n: e.instants for n, e in per_side.items()})
    print("mean SubDrift at the (online) instants, ft (reference: SubDrift I; others: II): "
          + ", ".join(f"{m} {v:.2f}" for m, v in sub.items()))
    results = {"drift": summary, "subdrift_ft": sub, "seconds": times}
    if not args.no_tracking:
        truth = [t for _, t in BagReader(args.bag).arrays([TRUTH_TOPIC])]
        x_range = tuple(json.loads((args.bag / "manifest.json").read_text())["covered_x_ft"])
        lines = ["| homographies | HOTA | DetA | AssA | MOTA | IDF1 |", "|---|---|---|---|---|---|"]
        results["tracking"] = {}
        for method in ("reference", "dynamic", "online"):
            t0 = time.perf_counter()
            s = _track(args.bag, cal, series[method], truth, x_range)
            times[f"track + evaluate ({method})"] = time.perf_counter() - t0
            results["tracking"][method] = s
            lines.append(f"| {method} | {s['hota']:.3f} | {s['det_a']:.3f} | {s['ass_a']:.3f} "
                         f"| {s['mota']:.3f} | {s['idf1']:.3f} |")
        (args.out / "tracking.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
    (args.out / "bench.json").write_text(json.dumps(results, indent=1))
    for stage, sec in times.items():
        print(f"  {stage:<42} {sec:7.1f} s")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

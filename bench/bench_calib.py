"""Benchmark: image 3D boxes -> roadway boxes on one core (figures, not a test).

Boxes are made in roadway coordinates inside a real I-24 camera-side's field of view,
projected into its image with a consistent P, and converted back (footprint through H,
height fit, back/front centres to the median, sizes).  Prints boxes/s, median of runs, by
the wall clock and by the process's CPU time (the same on an idle core; on a shared one the
CPU time leaves out the other processes' turns).  Target (issue 15): >= 2,000,000 boxes/s
on one core (issue 3: 500,000); the whole instrument makes ~34,400 detections/s.
Then the same boxes as camera frames of ``--per-frame`` boxes: one projection call per frame
(the roadway projection node's path) against all frames in one call (offline batch
tracking's ``project_image_frames``; ``--no-frames`` skips it).  Last, the closest-point
search alone (points/s) on the trusted range of the median and around the stored spline's
kink (x 25,800-26,900 ft, where the search must fall back to its global stage): the exact
``closest`` and the bulk path's ``closest_frames`` (the same search, with each foot's normal
and arc length).

    .venv/bin/python bench/bench_calib.py [--boxes 200000] [--runs 7] [--per-frame 5]
        [--no-frames] [--points 400000]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration, parse_side_name
from i24_calib.refit import refit_side
from i24_msgs_py.arrays import ImageBoxesArray
from i24_track.projection import project_image_boxes, project_image_frames

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("I24_DATA_DIR", ROOT.parent / "shared" / "data")) / "i24"
INSTRUMENT_DET_PER_S = 123_768_540 / 3600


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--boxes", type=int, default=200_000)
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--side", default="P10C01_EB")
    parser.add_argument("--per-frame", type=int, default=5, help="boxes per camera frame")
    parser.add_argument("--no-frames", action="store_true", help="skip the per-frame part")
    parser.add_argument("--points", type=int, default=400_000,
                        help="points of the closest-point part")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    cal = Calibration.load(DATA / "calibration_P01_P40")
    print(f"calibration loaded in {time.perf_counter() - t0:.2f} s "
          f"({len(cal.sides)} camera-sides)")
    camera, direction = parse_side_name(args.side, "--side")
    side = refit_side(cal.side(camera, direction)).side
    cal = Calibration(cal.roadway, {side.name: side}, cal.class_sizes)
    x0, x1, y0, y1 = side.extent or (0, 1000, 12, 60)
    rng = np.random.default_rng(0)
    n = args.boxes
    boxes = (rng.uniform(x0, x1, n), direction * rng.uniform(max(abs(y0), 17), 60, n),
             rng.uniform(10, 70, n), rng.uniform(5, 9, n), rng.uniform(4, 14, n),
             np.full(n, direction, np.int8))
    corners, _ = cal.roadway_to_image(camera, direction, *boxes)
    rates, cpu_rates = [], []
    for _ in range(args.runs):
        t, c = time.perf_counter(), time.process_time()
        result = cal.image_to_roadway(camera, direction, corners)
        cpu_rates.append(n / max(time.process_time() - c, 1e-9))
        rates.append(n / (time.perf_counter() - t))
    ok = result.reason == 0
    err = np.abs(result.x[ok] - boxes[0][ok]).max()
    med = statistics.median(rates)
    print(f"image boxes -> roadway boxes, {n:,} boxes on {args.side}, median of {args.runs}: "
          f"{med:,.0f} boxes/s (min {min(rates):,.0f}, max {max(rates):,.0f}); CPU time: "
          f"{statistics.median(cpu_rates):,.0f} boxes/s")
    print(f"valid {ok.mean():.4f}, max |x error| {err:.2e} ft")
    print(f"ratio to the whole instrument's {INSTRUMENT_DET_PER_S:,.0f} detections/s: "
          f"{med / INSTRUMENT_DET_PER_S:.1f}x; target 2,000,000 boxes/s")
    if not args.no_frames:
        frames_of(cal, camera, corners, args.per_frame, args.runs)
    closest_points(cal, args.points, args.runs)


def frames_of(cal: Calibration, camera: str, corners: np.ndarray, per_frame: int,
              runs: int) -> None:
    """Per-frame calls against one call over every frame, on the same boxes."""
    frames = [ImageBoxesArray(stamp_ns=k, camera_id=camera, corners=c,
                              classes=np.zeros(len(c)), confidences=np.ones(len(c)))
              for k, c in enumerate(np.array_split(corners, len(corners) // per_frame))]
    n = len(corners)
    rates = {}
    for name, run in (("per frame", lambda: [project_image_boxes(f, cal) for f in frames]),
                      ("frames together", lambda: project_image_frames(frames, cal))):
        times = []
        for _ in range(runs):
            t = time.perf_counter()
            run()
            times.append(time.perf_counter() - t)
        rates[name] = n / statistics.median(times)
        print(f"  {len(frames):,} frames of {per_frame} boxes, {name}: "
              f"{len(frames) / statistics.median(times):,.0f} frames/s, {rates[name]:,.0f} "
              f"boxes/s")
    print(f"  frames together / per frame: {rates['frames together'] / rates['per frame']:.1f}x")


def closest_points(cal: Calibration, n: int, runs: int) -> None:
    """Closest points on the median: trusted range and the kink's neighbourhood."""
    curve = cal.roadway.curve
    rng = np.random.default_rng(1)
    for label, (x0, x1), off in (("trusted x 0-21,500", (1.0, 21_500.0), 80.0),
                                 ("kink x 25,800-26,900", (25_800.0, 26_900.0), 120.0)):
        pos, _, normal = curve.frame(rng.uniform(x0, x1, n))
        pts = pos + rng.uniform(-off, off, n)[:, None] * normal
        for name, search in (("closest", curve.closest),
                             ("closest_frames", lambda q: curve.closest_frames(q).closest)):
            times = []
            for _ in range(runs):
                t = time.perf_counter()
                cp = search(pts)
                times.append(time.perf_counter() - t)
            print(f"{name}, {label}, |y| <= {off:.0f} ft, {n:,} points, median of {runs}: "
                  f"{n / statistics.median(times):,.0f} points/s; "
                  f"valid {(cp.reason == 0).mean():.4f}")


if __name__ == "__main__":
    main()

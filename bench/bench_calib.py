"""Benchmark: image 3D boxes -> roadway boxes on one core (figures, not a test).

Boxes are made in roadway coordinates inside a real I-24 camera-side's field of view,
projected into its image with a consistent P, and converted back (footprint through H,
height fit, back/front centres to the median, sizes).  Prints boxes/s, median of runs.
Target (issue 3): >= 500,000 boxes/s; the whole instrument makes ~34,400 detections/s.

    .venv/bin/python bench/bench_calib.py [--boxes 200000] [--runs 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration
from i24_calib.refit import refit_side

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("I24_DATA_DIR", ROOT.parent / "shared" / "data")) / "i24"
INSTRUMENT_DET_PER_S = 123_768_540 / 3600


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--boxes", type=int, default=200_000)
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--side", default="P10C01_EB")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    cal = Calibration.load(DATA / "calibration_P01_P40")
    print(f"calibration loaded in {time.perf_counter() - t0:.2f} s "
          f"({len(cal.sides)} camera-sides)")
    camera, _, d = args.side.rpartition("_")
    direction = 1 if d == "EB" else -1
    side = refit_side(cal.side(camera, direction)).side
    cal = Calibration(cal.roadway, {side.name: side}, cal.class_sizes)
    x0, x1, y0, y1 = side.extent or (0, 1000, 12, 60)
    rng = np.random.default_rng(0)
    n = args.boxes
    boxes = (rng.uniform(x0, x1, n), direction * rng.uniform(max(abs(y0), 17), 60, n),
             rng.uniform(10, 70, n), rng.uniform(5, 9, n), rng.uniform(4, 14, n),
             np.full(n, direction, np.int8))
    corners, _ = cal.roadway_to_image(camera, direction, *boxes)
    rates = []
    for _ in range(args.runs):
        t = time.perf_counter()
        result = cal.image_to_roadway(camera, direction, corners)
        rates.append(n / (time.perf_counter() - t))
    ok = result.reason == 0
    err = np.abs(result.x[ok] - boxes[0][ok]).max()
    med = statistics.median(rates)
    print(f"image boxes -> roadway boxes, {n:,} boxes on {args.side}, median of {args.runs}: "
          f"{med:,.0f} boxes/s (min {min(rates):,.0f}, max {max(rates):,.0f})")
    print(f"valid {ok.mean():.4f}, max |x error| {err:.2e} ft")
    print(f"ratio to the whole instrument's {INSTRUMENT_DET_PER_S:,.0f} detections/s: "
          f"{med / INSTRUMENT_DET_PER_S:.1f}x; target 500,000 boxes/s")


if __name__ == "__main__":
    main()

"""Measurement: SIFT-FLANN re-estimation when its reference frame was taken at another hour.

The pipeline matches every background to the bag's first background.  A real calibration's
reference frame comes from the day it was labeled, with the sun elsewhere and its shadows
across the road.  Here the reference frame is the empty road rendered with the camera's
reference pose P(0) and the sun turned by each ``--shifts`` azimuth (degrees); every 1-minute
background of the drift scenario is matched to it, and the SIFT-only homography is scored
against the true P (mean Full Drift, state plane ft) next to the pipeline's own reference.

    .venv/bin/python bench/bench_sift_reference.py [--bag bags/drift] [--shifts 0 45 90]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import cv2
import numpy as np

from i24_calib.calibration import Calibration
from i24_calib.reestimate.background import BackgroundConfig, backgrounds_from_bag
from i24_calib.reestimate.image_match import MatchRejected, SiftMatcher
from i24_calib.reestimate.metrics import TrueCameras, full_drift
from i24_calib.reestimate.report import region_points
from i24_sim.drift import DriftModel
from i24_sim.generate import generate
from i24_sim.geometry import builtin_site
from i24_sim.render import make_texture, render_frame
from i24_sim.roadside import make_roadside
from i24_sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]


def sift_drift(reference: np.ndarray, backgrounds: list, sides: list, cal: Calibration,
               truth: TrueCameras) -> list[float]:
    """Full Drift (ft) of ``H_ref G^-1`` per side and background matched to ``reference``."""
    matcher = SiftMatcher(reference)
    out = []
    for bg in backgrounds:
        try:
            g = matcher.match(bg.image).g
        except MatchRejected:
            continue
        frame = int(np.argmin(np.abs(truth.stamps_ns - bg.center_ns)))
        for side in sides:
            p_true = truth.at(side.camera_id, frame)
            out.append(full_drift(side.h @ np.linalg.inv(g), p_true,
                                  region_points(side, cal.roadway)).ft)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bag", type=Path, default=REPO / "bags" / "drift")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--shifts", type=float, nargs="+", default=[0.0, 45.0, 90.0])
    args = parser.parse_args()
    scenario = load_scenario(REPO / "scenarios" / "drift.yaml")
    if not (args.bag / "truth.npz").is_file():
        generate(scenario, args.seed, args.bag)
    site = builtin_site(scenario.road)
    drift = DriftModel(site, scenario.drift, args.seed)
    cal = Calibration.load(args.bag / "calibration")
    truth = TrueCameras.load(args.bag)
    bgs = backgrounds_from_bag(args.bag, site.camera_ids, BackgroundConfig(), progress=True)
    results: dict[str, list[float]] = {"first background (the pipeline)": []}
    for shift in args.shifts:
        results[f"empty road, sun {shift:+.0f} deg"] = []
    for cam in site.cameras:
        sides = [s for s in cal.sides.values() if s.camera_id == cam.camera_id]
        b = bgs[cam.camera_id]
        results["first background (the pipeline)"] += sift_drift(b[0].image, b, sides, cal,
                                                                 truth)
        texture, roadside = make_texture(site, cam, args.seed), make_roadside(site, cam,
                                                                              args.seed)
        for shift in args.shifts:
            render = dataclasses.replace(
                scenario.render, sun_azimuth_deg=scenario.render.sun_azimuth_deg + shift)
            frame = render_frame(texture, drift.camera(cam.camera_id, 0.0), np.zeros((0, 8, 2)),
                                 np.zeros(0), render, np.random.default_rng(args.seed),
                                 roadside=roadside)
            ok, jpeg = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY,
                                                    scenario.render.jpeg_quality])
            results[f"empty road, sun {shift:+.0f} deg"] += sift_drift(
                cv2.imdecode(jpeg, cv2.IMREAD_COLOR), b, sides, cal, truth)
    print("| SIFT-FLANN reference frame | mean Full Drift (ft) | instants |")
    print("|---|---|---|")
    for label, values in results.items():
        print(f"| {label} | {np.mean(values):.2f} | {len(values)} |")


if __name__ == "__main__":
    main()

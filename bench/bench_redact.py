"""Benchmark: redaction speed at 1080p and the plates it leaves legible (figures, not a test).

On ``scenarios/privacy.yaml`` (1080p frames, readable plates on every vehicle, 6 cameras,
6 s), generated here once per seed of ``--seeds`` into ``--work`` (seed 0 is the one the
bridging was developed on, seed 1 held out):

  1. legibility: the share of the legible plates (>= 16 px^2, >= 90 % uncovered, raw edge
     energy above ``LEGIBLE_EDGE_ENERGY``) that ``i24-redact`` makes illegible, with the
     simulator's truth boxes, with its detections (bridged as ``i24-redact`` does, as the
     ``i24-redactor`` node does with one frame of lookahead, and not bridged);
  2. speed, one OpenCV thread (``cv2.setNumThreads(1)``, "per core"): frames/s of
     ``Redactor.redact`` on decoded 1080p frames (a virtual mask and the frame's plates) and
     of ``redact_jpeg`` (one decode, the same, one encode), and of OpenCV's JPEG decode and
     encode alone, medians over ``--runs``.

Targets (issue #20): >= 99 % of legible plates covered; >= 60 frames/s per core at 1080p for
masks + plates.  Writes ``docs/figures/redaction.png``.

    .venv/bin/python bench/bench_redact.py [--runs 5] [--work bags/bench_redact]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import time
from pathlib import Path

import cv2
import numpy as np

from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import boxes_topic, image_topic
from i24_redact.bridging import BridgeConfig
from i24_redact.legibility import PlateScore, score_plates
from i24_redact.polygons import CameraRedactions, RedactionPlan
from i24_redact.redact_bag import redact_bag
from i24_redact.redactor import Redactor
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
HOUSE = np.array([[1400, 100], [1900, 100], [1900, 400], [1400, 400]], float)


def legibility(bag: Path, work: Path) -> dict[str, PlateScore]:
    runs = {"truth boxes": {"boxes": "truth"}, "detections, bridged": {},
            "detections, node (1 frame ahead)": {"bridge": BridgeConfig(lookahead_frames=1)},
            "detections, not bridged": {"bridge": None}}
    out = {}
    for name, kwargs in runs.items():
        target = work / name.replace(" ", "_").replace(",", "")
        shutil.rmtree(target, ignore_errors=True)
        redact_bag(bag, target, Redactor(), progress=False, **kwargs)  # type: ignore[arg-type]
        out[name] = score_plates(bag, target)
        shutil.rmtree(target)
    return out


def speed(bag: Path, runs: int) -> dict[str, float]:
    cv2.setNumThreads(1)
    cam = "P01C01"
    reader = BagReader(bag)
    jpegs = [(raw.log_time_ns, bytes(msg.data)) for raw, msg in reader.read([image_topic(cam)])]
    boxes = {a.stamp_ns: a for _, a in reader.arrays([boxes_topic(cam)])}
    images = [cv2.imdecode(np.frombuffer(j, np.uint8), cv2.IMREAD_COLOR) for _, j in jpegs]
    plan = RedactionPlan({cam: CameraRedactions(masks=(HOUSE,))})
    redactor = Redactor(plan=plan)
    rates: dict[str, list[float]] = {"redact (decoded)": [], "decode + redact + encode": [],
                                     "decode only": [], "encode only": []}
    quality = [cv2.IMWRITE_JPEG_QUALITY, redactor.config.jpeg_quality]
    for _ in range(runs):
        t0 = time.perf_counter()
        for _, data in jpegs:
            cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
        rates["decode only"].append(len(jpegs) / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for image in images:
            cv2.imencode(".jpg", image, quality)
        rates["encode only"].append(len(images) / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for (stamp, _), image in zip(jpegs, images, strict=True):
            b = boxes[stamp]
            redactor.redact(cam, stamp, image, b.corners, b.classes)
        rates["redact (decoded)"].append(len(images) / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for stamp, data in jpegs:
            b = boxes[stamp]
            redactor.redact_jpeg(cam, stamp, data, b.corners, b.classes)
        rates["decode + redact + encode"].append(len(jpegs) / (time.perf_counter() - t0))
    plates = np.mean([len(boxes[s].classes) for s, _ in jpegs])
    size = np.mean([len(data) for _, data in jpegs]) / 1e3
    print(f"speed: {len(jpegs)} frames of {cam} at {images[0].shape[1]}x{images[0].shape[0]} "
          f"({size:.0f} kB JPEG), {plates:.0f} boxes a frame, one virtual mask, one OpenCV "
          "thread")
    return {k: statistics.median(v) for k, v in rates.items()}


def figure(scores: dict[tuple[int, str], PlateScore], rates: dict[str, float], path: Path
           ) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.4))
    seeds = sorted({seed for seed, _ in scores})
    names = list(dict.fromkeys(name for _, name in scores))
    width = 0.8 / len(seeds)
    for i, seed in enumerate(seeds):
        a.bar(np.arange(len(names)) + (i - (len(seeds) - 1) / 2) * width,
              [100 * scores[(seed, n)].redacted_fraction for n in names], width,
              label=f"seed {seed}")
    a.set_xticks(np.arange(len(names)), [n.replace(", ", ",\n") for n in names])
    a.axhline(99, color="tab:red", ls="--", label="target 99 %")
    a.set_ylim(85, 100.5)
    a.set_ylabel("legible plates made illegible (%)")
    a.set_title("scenarios/privacy.yaml: 1080p, 6 cameras, 6 s")
    a.legend(loc="lower left", fontsize=8)
    labels = [k.replace(" + ", " +\n").replace(" (", "\n(") for k in rates]
    b.bar(labels, list(rates.values()), color="tab:green")
    b.axhline(60, color="tab:red", ls="--", label="target 60 frames/s")
    b.set_ylabel("frames/s, one core (median)")
    b.set_title("speed at 1080p: one mask + the frame's plates")
    b.legend(loc="upper right")
    for ax in (a, b):
        ax.tick_params(axis="x", labelsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"figure: {path}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--work", type=Path, default=REPO / "bags" / "bench_redact")
    p.add_argument("--figure", type=Path, default=REPO / "docs" / "figures" / "redaction.png")
    args = p.parse_args()
    scores: dict[tuple[int, str], PlateScore] = {}
    print(f"{'seed':>4} {'boxes':34} {'visible':>8} {'legible':>8} {'left':>6} {'covered':>8}")
    for seed in args.seeds:
        bag = args.work / ("privacy" if seed == 0 else f"privacy_s{seed}")
        if not bag.exists():
            args.work.mkdir(parents=True, exist_ok=True)
            generate(load_scenario(REPO / "scenarios" / "privacy.yaml"), seed, bag)
        for name, s in legibility(bag, args.work).items():
            scores[(seed, name)] = s
            print(f"{seed:4d} {name:34} {s.visible:8d} {s.legible:8d} {s.still_legible:6d} "
                  f"{100 * s.redacted_fraction:7.2f}%")
    rates = speed(args.work / "privacy", args.runs)
    for name, rate in rates.items():
        print(f"  {name:28} {rate:7.1f} frames/s  ({rate / 60:.2f}x the 60 frames/s target)")
    figure(scores, rates, args.figure)


if __name__ == "__main__":
    main()

"""Detector evaluation (``i24-eval-detector``): AP@0.5 on the enclosing 2D boxes, mean corner
error of matched boxes (px), and roadway-space recall / precision at IoU 0.1 after projection
with the bag's calibration -- next to the same roadway figures for the bag's simulated
detection set on the same frames.

Roadway truth, two ways: the vehicles the camera sees (truth pixel boxes at least 30 %
visible, projected like the detections: what a detector can find), and every vehicle whose
x lies in the camera-side's extent, hidden or not (the tracker's truth).

    i24-eval-detector MODEL.pt BAG [--every N] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from i24_calib.calibration import Calibration
from i24_detect.anchors import box_iou
from i24_detect.dataset import samples_from_bag
from i24_detect.inference import Detections, Detector
from i24_msgs_py.arrays import ImageBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cli import run_cli
from i24_msgs_py.cli_args import number
from i24_msgs_py.topics import TRUTH_TOPIC, boxes_topic
from i24_track.detection_eval import MatchCounts, evaluate_detections, match_frame
from i24_track.projection import project_image_boxes

__all__ = ["DetectorScores", "average_precision", "evaluate_bag", "main"]


@dataclass(frozen=True)
class DetectorScores:
    """ap50: AP at IoU 0.5 of enclosing boxes.  corner_error_px: mean corner distance of the
    AP matches.  road_recall, road_precision: at bird's-eye IoU 0.1 in roadway coordinates
    against the visible truth; sim_*: the same for the simulated detection set; *_all:
    against every vehicle in the extent.  frames, truth: frames and visible truth boxes."""

    ap50: float
    corner_error_px: float
    road_recall: float
    road_precision: float
    sim_recall: float
    sim_precision: float
    road_recall_all: float
    road_precision_all: float
    sim_recall_all: float
    sim_precision_all: float
    frames: int
    truth: int


def average_precision(dets: Sequence[Detections], truths: Sequence[np.ndarray],
                      iou: float = 0.5) -> tuple[float, float]:
    """All-point AP of enclosing boxes over frames, and the mean corner error (px) of the
    true positives.  ``truths``: per frame (M, 8, 2) corners."""
    scores, hits, errors = [], [], []
    total = sum(len(t) for t in truths)
    for det, gt in zip(dets, truths, strict=True):
        order = np.argsort(-det.confidences)
        used = np.zeros(len(gt), bool)
        if len(gt) and len(det.corners):
            d = torch.from_numpy(det.corners[order])
            g = torch.from_numpy(np.asarray(gt, np.float64))
            ov = box_iou(torch.cat([d.amin(1), d.amax(1)], 1),
                         torch.cat([g.amin(1), g.amax(1)], 1)).numpy()
        for rank, k in enumerate(order):
            scores.append(det.confidences[k])
            if not len(gt):
                hits.append(False)
                continue
            cand = np.where(used, -1.0, ov[rank])
            j = int(np.argmax(cand))
            ok = cand[j] >= iou
            hits.append(bool(ok))
            if ok:
                used[j] = True
                errors.append(np.linalg.norm(det.corners[k] - gt[j], axis=1).mean())
    if total == 0 or not scores:
        return 0.0, float("nan")
    hit = np.array(hits)[np.argsort(-np.array(scores))]
    tp = np.cumsum(hit)
    recall = tp / total
    precision = tp / np.arange(1, len(hit) + 1)
    precision = np.maximum.accumulate(precision[::-1])[::-1]  # the envelope
    ap = float(np.sum(np.diff(np.concatenate([[0.0], recall])) * precision))
    return ap, float(np.mean(errors)) if errors else float("nan")


def evaluate_bag(detector: Detector, bag: str | Path, every: int = 5, batch: int = 8,
                 progress: bool = True) -> tuple[DetectorScores, list[ImageBoxesArray]]:
    """Scores of ``detector`` on every ``every``-th frame of each camera of ``bag``."""
    samples = samples_from_bag(bag, detector.input_size, every, progress=progress)
    cal = Calibration.load(Path(bag) / "calibration")
    dets: list[Detections] = []
    for i in tqdm(range(0, len(samples), batch), desc="detecting", unit="batch",
                  disable=not progress):
        chunk = samples[i:i + batch]
        dets += detector.detect(np.stack([s.image for s in chunk]), chunk[0].scale)
    truths = [s.corners / s.scale for s in samples]
    ap, err = average_precision(dets, truths)
    frames = [ImageBoxesArray(stamp_ns=s.stamp_ns, camera_id=s.camera_id, corners=d.corners,
                              classes=d.classes, confidences=d.confidences)
              for s, d in zip(samples, dets, strict=True)]
    visible = {(s.camera_id, s.stamp_ns): ImageBoxesArray(
        stamp_ns=s.stamp_ns, camera_id=s.camera_id, corners=t, classes=s.classes,
        confidences=np.ones(len(t))) for s, t in zip(samples, truths, strict=True)}
    truth = {t.stamp_ns: t for _, t in BagReader(bag).arrays([TRUTH_TOPIC])}
    sim_frames = [b for _, b in BagReader(bag).arrays([boxes_topic(c) for c in cal.camera_ids])
                  if (b.camera_id, b.stamp_ns) in visible]
    model, sim = _visible(frames, visible, cal), _visible(sim_frames, visible, cal)
    model_all = _total(evaluate_detections(frames, truth, cal))
    sim_all = _total(evaluate_detections(sim_frames, truth, cal))
    scores = DetectorScores(ap, err, model.recall, model.precision, sim.recall, sim.precision,
                            model_all.recall, model_all.precision, sim_all.recall,
                            sim_all.precision, len(samples), sum(len(t) for t in truths))
    return scores, frames


def _visible(frames: Sequence[ImageBoxesArray],
             truth: dict[tuple[str, int], ImageBoxesArray], cal: Calibration) -> MatchCounts:
    """Matches against the visible truth boxes of the same frame, projected alike."""
    total = MatchCounts()
    for boxes in frames:
        gt = project_image_boxes(truth[(boxes.camera_id, boxes.stamp_ns)], cal)
        road = project_image_boxes(boxes, cal)
        for d in (1, -1):
            total.add(match_frame(road.select(road.direction == d), gt, gt.direction == d))
    return total


def _total(per_side: dict[str, MatchCounts]) -> MatchCounts:
    total = MatchCounts()
    for c in per_side.values():
        total.add(c)
    return total


def _main(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog="i24-eval-detector", description=__doc__.split("\n\n")[0])
    p.add_argument("model", type=Path)
    p.add_argument("bag", type=Path)
    p.add_argument("--every", type=number(int, lo=1), default=5,
                   help="every n-th frame per camera")
    p.add_argument("--device", default="cpu")
    p.add_argument("--json", type=Path)
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    scores, _ = evaluate_bag(Detector(args.model, args.device), args.bag, args.every,
                             progress=not args.quiet)
    print(f"{scores.frames} frames, {scores.truth} truth boxes (visible >= 30 %)")
    print(f"  AP@0.5 (2D enclosing boxes) {scores.ap50:.3f}, mean corner error "
          f"{scores.corner_error_px:.2f} px")
    print(f"  roadway IoU 0.1, visible truth: model recall {scores.road_recall:.3f} precision "
          f"{scores.road_precision:.3f}; simulated detection set recall {scores.sim_recall:.3f}"
          f" precision {scores.sim_precision:.3f}")
    print(f"  roadway IoU 0.1, every vehicle in view: model recall {scores.road_recall_all:.3f}"
          f" precision {scores.road_precision_all:.3f}; simulated detection set recall "
          f"{scores.sim_recall_all:.3f} precision {scores.sim_precision_all:.3f}")
    if args.json:
        args.json.write_text(json.dumps(asdict(scores), indent=1))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-eval-detector``."""
    return run_cli("i24-eval-detector", _main, argv)


if __name__ == "__main__":
    sys.exit(main())

"""Detection-level evaluation in roadway space: projected boxes vs truth at lax IoU 0.1.

For each frame and camera-side, the truth is every vehicle whose reference x lies in the
side's extent; detections and truth are matched by the Hungarian algorithm on bird's-eye IoU,
a pair counting if IoU >= the threshold (the benchmark's 0.1).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import ImageBoxesArray, RoadwayBoxesArray, TracksArray
from i24_track.iou import intervals, pairwise_iou
from i24_track.projection import ProjectionStats, project_image_boxes

__all__ = ["LAX_IOU", "MatchCounts", "evaluate_detections", "match_camera_frame", "match_frame"]

LAX_IOU = 0.1


@dataclass
class MatchCounts:
    """Accumulated matches (mutable, one per caller)."""

    tp: int = 0
    fp: int = 0
    fn: int = 0
    x_err_sum: float = 0.0
    y_err_sum: float = 0.0

    def add(self, other: MatchCounts) -> None:
        self.tp += other.tp
        self.fp += other.fp
        self.fn += other.fn
        self.x_err_sum += other.x_err_sum
        self.y_err_sum += other.y_err_sum

    @property
    def recall(self) -> float:
        return self.tp / max(self.tp + self.fn, 1)

    @property
    def precision(self) -> float:
        return self.tp / max(self.tp + self.fp, 1)

    @property
    def mean_x_err(self) -> float:
        return self.x_err_sum / max(self.tp, 1)

    @property
    def mean_y_err(self) -> float:
        return self.y_err_sum / max(self.tp, 1)


def _boxes(b: RoadwayBoxesArray | TracksArray, sel: np.ndarray | slice = slice(None)
           ) -> tuple[np.ndarray, ...]:
    return intervals(b.x[sel], b.y[sel], b.length[sel], b.width[sel], b.direction[sel])


def match_frame(dets: RoadwayBoxesArray, truth: TracksArray | RoadwayBoxesArray,
                truth_mask: np.ndarray,
                threshold: float = LAX_IOU) -> MatchCounts:
    """Match one frame's detections of a camera-side against the masked truth."""
    gt = np.flatnonzero(truth_mask)
    counts = MatchCounts()
    if len(dets) == 0 or len(gt) == 0:
        counts.fp, counts.fn = len(dets), len(gt)
        return counts
    iou = pairwise_iou(_boxes(dets), _boxes(truth, gt))
    rows, cols = linear_sum_assignment(-iou)
    ok = iou[rows, cols] >= threshold
    rows, cols = rows[ok], cols[ok]
    counts.tp = len(rows)
    counts.fp = len(dets) - len(rows)
    counts.fn = len(gt) - len(rows)
    counts.x_err_sum = float(np.abs(dets.x[rows] - truth.x[gt[cols]]).sum())
    counts.y_err_sum = float(np.abs(dets.y[rows] - truth.y[gt[cols]]).sum())
    return counts


def match_camera_frame(road: RoadwayBoxesArray, camera_id: str, truth: TracksArray,
                       calibration: Calibration, threshold: float = LAX_IOU
                       ) -> dict[str, MatchCounts]:
    """One camera frame's projected boxes against the truth of their stamp, per camera-side
    (truth: every vehicle whose x lies in the side's extent)."""
    out = {}
    for d in (1, -1):
        side = calibration.sides.get(f"{camera_id}_{'EB' if d > 0 else 'WB'}")
        if side is None or side.extent is None:
            continue
        x0, x1 = side.extent[:2]
        mask = (truth.direction == d) & (truth.x >= x0) & (truth.x <= x1)
        out[side.name] = match_frame(road.select(road.direction == d), truth, mask, threshold)
    return out


def evaluate_detections(frames: Iterable[ImageBoxesArray], truth: Mapping[int, TracksArray],
                        calibration: Calibration, stats: ProjectionStats | None = None,
                        threshold: float = LAX_IOU) -> dict[str, MatchCounts]:
    """Per camera-side matches of image detections, projected with ``calibration``, against
    the truth of their stamp (:func:`match_camera_frame`)."""
    per_side: dict[str, MatchCounts] = {}
    for boxes in frames:
        gt = truth.get(boxes.stamp_ns)
        if gt is None:
            continue
        road = project_image_boxes(boxes, calibration, stats)
        for name, counts in match_camera_frame(road, boxes.camera_id, gt, calibration,
                                               threshold).items():
            per_side.setdefault(name, MatchCounts()).add(counts)
    return per_side

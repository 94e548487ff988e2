"""The Oracle: the same fused detections, but each takes the identity of the truth vehicle
it overlaps most (IoU >= phi_min, Hungarian), unmatched boxes dropped.  It bounds what any
association can achieve on a detection set."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray, TrackStatus
from i24_track.assignment import sparse_assignment
from i24_track.iou import intervals, pairwise_iou_sparse
from i24_track.trackers.config import TrackerConfig
from i24_track.trackers.kalman_tracker import fuse_boxes
from i24_track.trajectories import Trajectory

__all__ = ["OracleTracker"]


class OracleTracker:
    """``update(boxes)`` labels boxes with truth ids from ``truth`` (TracksArray per stamp)."""

    def __init__(self, truth: Iterable[TracksArray], config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig(name="oracle")
        self._truth = {t.stamp_ns: t for t in truth}
        self.reset()

    def reset(self) -> None:
        self.trajectories: dict[int, Trajectory] = {}
        self.dropped: dict[str, int] = {}

    def update(self, boxes: RoadwayBoxesArray) -> TracksArray:
        cfg = self.config
        boxes = fuse_boxes(boxes, cfg, self.dropped)  # the same boxes the trackers see
        gt = self._truth.get(boxes.stamp_ns, TracksArray(stamp_ns=boxes.stamp_ns))
        i, j, iou = pairwise_iou_sparse(
            intervals(boxes.x, boxes.y, boxes.length, boxes.width, boxes.direction),
            intervals(gt.x, gt.y, gt.length, gt.width, gt.direction))
        keep = iou >= cfg.min_iou
        r, c = sparse_assignment(i[keep], j[keep], 1 - iou[keep], len(boxes), len(gt))
        self.dropped["unmatched"] = self.dropped.get("unmatched", 0) + len(boxes) - len(r)
        ids = gt.ids[c].astype(np.int64)
        states = np.column_stack([boxes.x[r], boxes.y[r], boxes.length[r], boxes.width[r],
                                  boxes.height[r], gt.speed[c]])
        for k, tid in enumerate(ids.tolist()):
            traj = self.trajectories.setdefault(tid, Trajectory(
                tid, int(boxes.classes[r[k]]), int(boxes.direction[r[k]])))
            traj.stamps.append(boxes.stamp_ns)
            traj.states.append(states[k])
        n = len(r)
        return TracksArray(stamp_ns=boxes.stamp_ns, ids=ids.astype(np.uint64), x=states[:, 0],
                           y=states[:, 1], length=states[:, 2], width=states[:, 3],
                           height=states[:, 4], speed=states[:, 5],
                           direction=boxes.direction[r], classes=boxes.classes[r],
                           confidences=boxes.confidences[r],
                           status=np.full(n, TrackStatus.CONFIRMED))

    def finish(self) -> list[Trajectory]:
        done = [t for t in self.trajectories.values() if len(t) >= self.config.min_length]
        self.trajectories = {}
        return sorted(done, key=lambda t: t.id)

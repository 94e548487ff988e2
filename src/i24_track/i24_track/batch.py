"""Offline batch tracking of a scenario bag: detections -> roadway boxes -> tracker -> tracks.

The same cores the streaming nodes use, without the middleware.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_msgs_py.arrays import HomographyRecord, RoadwayBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import boxes_topic
from i24_track.projection import ProjectionStats, TimedCalibration, project_image_boxes
from i24_track.trackers import KalmanTracker, OracleTracker
from i24_track.trajectories import Trajectory

__all__ = ["merge_boxes", "roadway_frames", "run_tracker"]

_BOX_FIELDS = [f.name for f in dataclasses.fields(RoadwayBoxesArray) if f.name != "stamp_ns"]


def merge_boxes(parts: Sequence[RoadwayBoxesArray], stamp_ns: int) -> RoadwayBoxesArray:
    """All cameras' boxes of one time as one container."""
    if not parts:
        return RoadwayBoxesArray(stamp_ns=stamp_ns)
    return RoadwayBoxesArray(stamp_ns=stamp_ns, **{
        k: np.concatenate([getattr(p, k) for p in parts]) for k in _BOX_FIELDS})


def roadway_frames(bag: str | Path, calibration: Calibration,
                   stats: ProjectionStats | None = None,
                   homographies: Iterable[HomographyRecord] = ()) -> list[RoadwayBoxesArray]:
    """Every camera's detections of a bag projected and merged per stamp, in stamp order.

    ``homographies``: time-indexed records (e.g. a re-estimated series) used where they
    cover a stamp, the calibration's own H / P elsewhere (the homography service's rule)."""
    timed = TimedCalibration(calibration,
                             HomographyStore.with_reference(calibration, homographies))
    per_stamp: dict[int, list[RoadwayBoxesArray]] = defaultdict(list)
    topics = [boxes_topic(c) for c in calibration.camera_ids]
    for _, boxes in BagReader(bag).arrays(topics):
        cal = timed.at(boxes.camera_id, boxes.stamp_ns)
        if cal is None:
            if stats is not None:
                stats.boxes_in += len(boxes)
                stats.drop("no_homography", len(boxes))
            continue
        per_stamp[boxes.stamp_ns].append(project_image_boxes(boxes, cal, stats))
    return [merge_boxes(per_stamp[s], s) for s in sorted(per_stamp)]


def run_tracker(tracker: KalmanTracker | OracleTracker, frames: Iterable[RoadwayBoxesArray]
                ) -> list[Trajectory]:
    """Step the tracker over the frames and finish it."""
    for frame in frames:
        tracker.update(frame)
    return tracker.finish()

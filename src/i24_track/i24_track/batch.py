"""Offline batch tracking of a scenario bag: detections -> roadway boxes -> tracker -> tracks.

The same cores the streaming nodes use, without the middleware.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_msgs_py.arrays import HomographyRecord, RoadwayBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import boxes_topic
from i24_track.projection import ProjectionStats, TimedCalibration, project_image_boxes
from i24_track.step import Step, group_steps
from i24_track.trackers import KalmanTracker
from i24_track.trajectories import Trajectory

__all__ = ["roadway_steps", "run_tracker"]


def roadway_steps(bag: str | Path, calibration: Calibration,
                  stats: ProjectionStats | None = None,
                  homographies: Iterable[HomographyRecord] = (),
                  step_s: float = 0.0) -> list[Step]:
    """Every camera's detections of a bag projected and grouped into tracker steps.

    ``step_s``: 0 groups the messages of equal stamps (synchronized cameras), else those of
    each clock-aligned ``step_s`` interval, every box keeping its own stamp.
    ``homographies``: time-indexed records (e.g. a re-estimated series) used where they
    cover a stamp, the calibration's own H / P elsewhere (the homography service's rule)."""
    timed = TimedCalibration(calibration,
                             HomographyStore.with_reference(calibration, homographies))
    parts: list[RoadwayBoxesArray] = []
    topics = [boxes_topic(c) for c in calibration.camera_ids]
    for _, boxes in BagReader(bag).arrays(topics):
        cal = timed.at(boxes.camera_id, boxes.stamp_ns)
        if cal is None:
            if stats is not None:
                stats.boxes_in += len(boxes)
                stats.drop("no_homography", len(boxes))
            continue
        parts.append(project_image_boxes(boxes, cal, stats))
    return group_steps(parts, int(round(step_s * 1e9)))


def run_tracker(tracker: KalmanTracker, steps: Iterable[Step | RoadwayBoxesArray]
                ) -> list[Trajectory]:
    """Step the tracker (any of the registry's, the Oracle included) and finish it."""
    for step in steps:
        tracker.update(step)
    return tracker.finish()

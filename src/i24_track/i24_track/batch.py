"""Offline batch tracking of a scenario bag: detections -> roadway boxes -> tracker -> tracks.

The same cores the streaming nodes use, without the middleware.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from tqdm import tqdm

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_msgs_py.arrays import HomographyRecord, ImageBoxesArray, RoadwayBoxesArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.topics import ROADWAY_BOXES_TOPIC, boxes_topic
from i24_track.projection import ProjectionStats, TimedCalibration, project_image_frames
from i24_track.step import Step, group_steps
from i24_track.trackers import KalmanTracker
from i24_track.trajectories import Trajectory

__all__ = ["has_roadway_detections", "roadway_detection_steps", "roadway_steps", "run_tracker"]

_BATCH_MESSAGES = 20_000   # frames held before they are projected together
_Pending = dict[int, tuple[Calibration, list[int], list[ImageBoxesArray]]]


def roadway_steps(bag: str | Path, calibration: Calibration,
                  stats: ProjectionStats | None = None,
                  homographies: Iterable[HomographyRecord] = (),
                  step_s: float = 0.0, progress: bool = False,
                  strict: bool = False) -> list[Step]:
    """Every camera's detections of a bag projected and grouped into tracker steps.

    ``step_s``: 0 groups the messages of equal stamps (synchronized cameras), else those of
    each clock-aligned ``step_s`` interval, every box keeping its own stamp.
    ``homographies``: time-indexed records (e.g. a re-estimated series) used where they
    cover a stamp, the calibration's own H / P elsewhere (the homography service's rule).
    ``progress``: a progress bar over the bag's box messages.  ``strict``: a truncated bag or
    a bad chunk is an error (else it is reported in ``stats.problems``)."""
    timed = TimedCalibration(calibration,
                             HomographyStore.with_reference(calibration, homographies))
    topics = [boxes_topic(c) for c in calibration.camera_ids]
    reader = BagReader(bag, strict=strict)
    counts = reader.message_counts()
    # messages under the same homographies are projected together, then put back in order
    parts: list[RoadwayBoxesArray | None] = []
    pending: _Pending = {}
    for _, boxes in tqdm(reader.arrays(topics), desc="projecting", unit="msg",
                         total=sum(counts.get(t, 0) for t in topics) or None,
                         disable=not progress):
        cal = timed.at(boxes.camera_id, boxes.stamp_ns)
        if cal is None:
            if stats is not None:
                stats.boxes_in += len(boxes)
                stats.drop("no_homography", len(boxes))
            continue
        _, index, frames = pending.setdefault(id(cal), (cal, [], []))
        index.append(len(parts))
        frames.append(boxes)
        parts.append(None)
        if len(parts) % _BATCH_MESSAGES == 0:
            _project_pending(pending, parts, stats)
    _project_pending(pending, parts, stats)
    if stats is not None:
        stats.problems.extend(reader.problems)
    return group_steps([p for p in parts if p is not None], int(round(step_s * 1e9)))


def has_roadway_detections(bag: str | Path) -> bool:
    """True if the bag holds fused roadway detections (``/i24/roadway/boxes``), as an
    imported I-24 Video detection set does."""
    return ROADWAY_BOXES_TOPIC in BagReader(bag).topics()


def roadway_detection_steps(bag: str | Path, step_s: float = 0.0, progress: bool = False,
                            strict: bool = False,
                            stats: ProjectionStats | None = None) -> list[Step]:
    """A bag's roadway detections (already in roadway coordinates: nothing to project)
    grouped into tracker steps as :func:`roadway_steps` does (``strict``, ``stats``: as
    there)."""
    reader = BagReader(bag, strict=strict)
    total = reader.message_counts().get(ROADWAY_BOXES_TOPIC)
    frames = [boxes for _, boxes in tqdm(reader.arrays([ROADWAY_BOXES_TOPIC]), total=total,
                                         desc="reading", unit="msg", disable=not progress)]
    if stats is not None:
        stats.problems.extend(reader.problems)
    return group_steps(frames, int(round(step_s * 1e9)))


def _project_pending(pending: _Pending, parts: list[RoadwayBoxesArray | None],
                     stats: ProjectionStats | None) -> None:
    """Project every pending group of frames into its places in ``parts``; empty it."""
    for cal, index, frames in pending.values():
        for k, part in zip(index, project_image_frames(frames, cal, stats), strict=True):
            parts[k] = part
    pending.clear()


def run_tracker(tracker: KalmanTracker, steps: Iterable[Step | RoadwayBoxesArray],
                progress: bool = False) -> list[Trajectory]:
    """Step the tracker (any of the registry's, the Oracle included) and finish it."""
    for step in tqdm(steps, desc=f"tracking ({tracker.config.name})", unit="step",
                     disable=not progress):
        tracker.update(step)
    return tracker.finish()

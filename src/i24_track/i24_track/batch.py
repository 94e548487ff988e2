"""Offline tracking of a bag: detections -> roadway boxes -> tracker -> tracks, streamed.

The same cores the streaming nodes use, without the middleware.  Every stage streams, so
an hour of the whole instrument runs in bounded memory: the bag's messages are projected a
window at a time (:mod:`~i24_track.stream_steps`), steps go to the tracker one by one, and
the tracks are written as they become final (:class:`~i24_track.frame_stream.FrameStream`).
The list functions (:func:`roadway_steps`, ...) are the same streams gathered, for callers
that hold a small run in memory.
"""

from __future__ import annotations

import itertools
import shutil
import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_msgs_py.arrays import HomographyRecord, RoadwayBoxesArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.time_space import TimeSpaceRaster
from i24_msgs_py.topics import ROADWAY_BOXES_TOPIC, TRACKS_TOPIC, boxes_topic
from i24_track.frame_stream import REJOIN_S, FrameStream
from i24_track.projection import ProjectionStats, TimedCalibration
from i24_track.step import Step, step_key
from i24_track.stream_steps import REORDER_S, stream_image_steps
from i24_track.trackers import KalmanTracker
from i24_track.trajectories import Trajectory

__all__ = ["TrackRun", "has_roadway_detections", "roadway_detection_steps", "roadway_steps",
           "run_tracker", "stream_roadway_detection_steps", "stream_roadway_steps",
           "track_to_bags"]


def stream_roadway_steps(bag: str | Path, calibration: Calibration,
                         stats: ProjectionStats | None = None,
                         homographies: Iterable[HomographyRecord] = (),
                         step_s: float = 0.0, progress: bool = False,
                         strict: bool = False) -> Iterator[Step]:
    """Every camera's detections of a bag projected and grouped into tracker steps, as a
    stream.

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
    with tqdm(desc="projecting", unit="msg", total=sum(counts.get(t, 0) for t in topics)
              or None, disable=not progress, mininterval=1.0) as bar:
        yield from stream_image_steps(reader, topics, timed, stats, step_s,
                                      progress=bar if progress else None)
    if stats is not None:
        stats.problems.extend(reader.problems)


def roadway_steps(bag: str | Path, calibration: Calibration,
                  stats: ProjectionStats | None = None,
                  homographies: Iterable[HomographyRecord] = (),
                  step_s: float = 0.0, progress: bool = False,
                  strict: bool = False) -> list[Step]:
    """:func:`stream_roadway_steps` gathered in a list."""
    return list(stream_roadway_steps(bag, calibration, stats, homographies, step_s,
                                     progress, strict))


def has_roadway_detections(bag: str | Path) -> bool:
    """True if the bag holds fused roadway detections (``/i24/roadway/boxes``), as an
    imported I-24 Video detection set does."""
    return ROADWAY_BOXES_TOPIC in BagReader(bag).topics()


def stream_roadway_detection_steps(bag: str | Path, step_s: float = 0.0,
                                   progress: bool = False, strict: bool = False,
                                   stats: ProjectionStats | None = None) -> Iterator[Step]:
    """A bag's roadway detections (already in roadway coordinates: nothing to project)
    grouped into tracker steps as :func:`stream_roadway_steps` does (``strict``, ``stats``:
    as there), messages up to ``REORDER_S`` out of order still joining their step."""
    reader = BagReader(bag, strict=strict)
    total = reader.message_counts().get(ROADWAY_BOXES_TOPIC)
    step_ns, reorder_ns = int(round(step_s * 1e9)), int(round(REORDER_S * 1e9))
    bins: dict[int, list[RoadwayBoxesArray]] = {}
    done: int | None = None
    for _, boxes in tqdm(reader.arrays([ROADWAY_BOXES_TOPIC]), total=total, desc="reading",
                         unit="msg", disable=not progress, mininterval=1.0):
        key = step_key(boxes.stamp_ns, step_ns)
        if done is not None and key <= done:
            if stats is not None:
                stats.drop("late", len(boxes))
            continue
        bins.setdefault(key, []).append(boxes)
        cut = max(bins) - reorder_ns
        for k in sorted(k for k in bins if k < cut):
            yield Step.of(bins.pop(k))
            done = k
    for k in sorted(bins):
        yield Step.of(bins[k])
    if stats is not None:
        stats.problems.extend(reader.problems)


def roadway_detection_steps(bag: str | Path, step_s: float = 0.0, progress: bool = False,
                            strict: bool = False,
                            stats: ProjectionStats | None = None) -> list[Step]:
    """:func:`stream_roadway_detection_steps` gathered in a list."""
    return list(stream_roadway_detection_steps(bag, step_s, progress, strict, stats))


def run_tracker(tracker: KalmanTracker, steps: Iterable[Step | RoadwayBoxesArray],
                progress: bool = False) -> list[Trajectory]:
    """Step the tracker (any of the registry's, the Oracle included) and finish it."""
    for step in tqdm(steps, desc=f"tracking ({tracker.config.name})", unit="step",
                     disable=not progress):
        tracker.update(step)
    return tracker.finish()


@dataclass
class TrackRun:
    """What one tracker did in :func:`track_to_bags`: seconds in its updates, boxes it was
    given, steps, frames written and distinct ids written."""

    seconds: float = 0.0
    boxes: int = 0
    steps: int = 0
    frames: int = 0
    ids: int = 0

    @property
    def boxes_per_s(self) -> float:
        return self.boxes / self.seconds if self.seconds > 0 else 0.0


def track_to_bags(trackers: Mapping[str, KalmanTracker], steps: Iterable[Step],
                  outs: Mapping[str, Path], progress: bool = False,
                  rasters: Mapping[str, TimeSpaceRaster] | None = None
                  ) -> dict[str, TrackRun]:
    """Run every tracker over the same stream of steps (in lockstep: the steps are made
    once and held one at a time) and write each one's tracks to its bag in ``outs`` (one
    ``TracksArray`` per step stamp, gaps interpolated), as they become final.

    ``rasters``: time-space diagrams to fill on the way: ``"detections"`` with every
    step's boxes, a tracker's name with its tracks' states (speed as the value)."""
    rasters = rasters or {}
    runs = {name: TrackRun() for name in trackers}
    streams = {name: FrameStream(t.log, t.config.min_length,
                                 rejoin_s=REJOIN_S if t.cascade.reuses_ids else 0.0)
               for name, t in trackers.items()}   # only the Oracle gives an id back
    seen: dict[str, set[int]] = {name: set() for name in trackers}
    steps = iter(steps)
    first = next(steps, None)       # a bad input fails here, before any output exists
    writers = {name: BagWriter(outs[name]) for name in trackers}
    done = False
    try:
        for step in tqdm(itertools.chain([first] if first is not None else [], steps),
                         desc="tracking", unit="step", disable=not progress,
                         mininterval=1.0):
            if "detections" in rasters:
                rasters["detections"].add(step.box_stamps_ns, step.boxes.x,
                                          step.boxes.direction)
            for name, tracker in trackers.items():
                t0 = time.perf_counter()
                current = tracker.update(step)
                run = runs[name]
                run.seconds += time.perf_counter() - t0
                run.boxes += len(step)
                run.steps += 1
                _write(writers[name], streams[name].step(step.stamp_ns, current.ids.tolist()),
                       run, seen[name], rasters.get(name))
        for name, tracker in trackers.items():
            t0 = time.perf_counter()
            tracker.finish()
            runs[name].seconds += time.perf_counter() - t0
            _write(writers[name], streams[name].finish(), runs[name], seen[name],
                   rasters.get(name))
        done = True
    finally:
        for writer in writers.values():
            writer.close()
        if not done:   # a failure part way: no half-written tracks bag is left behind
            for name in trackers:
                shutil.rmtree(outs[name], ignore_errors=True)
    return runs


def _write(writer: BagWriter, frames: list, run: TrackRun, seen: set[int],
           raster: TimeSpaceRaster | None) -> None:
    for frame in frames:
        writer.write(TRACKS_TOPIC, frame.stamp_ns, frame)
        seen.update(frame.ids.tolist())
        if raster is not None:
            raster.add(np.full(len(frame), frame.stamp_ns), frame.x, frame.direction,
                       frame.speed)
    run.frames += len(frames)
    run.ids = len(seen)

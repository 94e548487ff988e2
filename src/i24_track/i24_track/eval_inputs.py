"""What an evaluation reads, checked before it is scored: tracks, truth, the detections'
time range, and that they belong together.

A tracks bag that was cut short, or that holds non-finite or negative states, is refused by
name (the caller may allow the first and drop the second, counted): an evaluator that
scores what it was not given would lie.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cdr import image_boxes_columns
from i24_msgs_py.errors import ConfigError, I24Error
from i24_msgs_py.settings import read_json_mapping
from i24_msgs_py.topics import GPS_TOPIC, ROADWAY_BOXES_TOPIC, TRACKS_TOPIC, TRUTH_TOPIC

__all__ = [
    "SOURCE_FILE",
    "LoadedTracks",
    "check_frame",
    "check_same_scenario",
    "detections_time_range",
    "gps_topic_or_truth",
    "load_tracks",
    "load_truth",
    "scenario_id",
    "write_source",
]

#: Written beside a tracks bag by ``i24-track``: which detections it was made from.
SOURCE_FILE = "source.json"
_STATE_FIELDS = ("x", "y", "length", "width", "height", "speed")
_SIZE_FIELDS = ("length", "width", "height")


@dataclass(frozen=True)
class LoadedTracks:
    """Tracks as read: the frames, how many non-finite states were dropped, problems."""

    frames: list[TracksArray]
    dropped_nonfinite: int
    problems: tuple[str, ...]


def _bad_rows(frame: TracksArray) -> tuple[np.ndarray, np.ndarray]:
    """(non-finite rows, negative-size rows) of one frame, bool (N,)."""
    nonfinite = np.zeros(len(frame), bool)
    for name in _STATE_FIELDS:
        nonfinite |= ~np.isfinite(getattr(frame, name))
    negative = np.zeros(len(frame), bool)
    for name in _SIZE_FIELDS:
        negative |= getattr(frame, name) < 0
    return nonfinite, negative & ~nonfinite


def _all_good(frame: TracksArray) -> bool:
    """Whether every state is finite with sizes >= 0, by reductions (a sum is finite only
    if every term is; an overflowing one sends the frame to :func:`_bad_rows`)."""
    if not len(frame):
        return True
    with np.errstate(over="ignore", invalid="ignore"):
        total = sum(float(getattr(frame, name).sum(dtype=np.float64)) for name in _STATE_FIELDS)
    return math.isfinite(total) and min(float(getattr(frame, name).min())
                                        for name in _SIZE_FIELDS) >= 0


def _first_bad(path: Path, frame: TracksArray, rows: np.ndarray, what: str) -> str:
    k = int(np.flatnonzero(rows)[0])
    fields = [n for n in _STATE_FIELDS
              if not np.isfinite(getattr(frame, n)[k]) or (n in _SIZE_FIELDS
                                                            and getattr(frame, n)[k] < 0)]
    return (f"{path}: {TRACKS_TOPIC} at {frame.stamp_ns} ns: track {int(frame.ids[k])} has "
            f"{what} {', '.join(fields)} ({int(rows.sum())} such states in this message)")


def load_tracks(path: str | Path, *, allow_truncated: bool = False,
                drop_nonfinite: bool = False) -> LoadedTracks:
    """The ``/i24/tracks`` frames of a bag, validated.

    Raises ``I24Error`` for a truncated bag (unless ``allow_truncated``), a bag without
    tracks, a non-finite state (unless ``drop_nonfinite``: dropped and counted) and a negative
    size."""
    path = Path(path)
    reader = BagReader(path)
    frames = [t for _, t in reader.arrays([TRACKS_TOPIC])]
    if reader.problems and not allow_truncated:
        raise I24Error(f"{reader.problems[0]}; refusing to score a partial run "
                       "(--allow-truncated scores what is there)")
    if not frames:
        raise I24Error(f"{path}: no tracks on {TRACKS_TOPIC}")
    out, dropped = [], 0
    for frame in frames:
        frame, n = check_frame(path, frame, drop_nonfinite)
        dropped += n
        out.append(frame)
    return LoadedTracks(out, dropped, tuple(reader.problems))


def check_frame(path: Path, frame: TracksArray, drop_nonfinite: bool
                ) -> tuple[TracksArray, int]:
    """``frame`` checked: a negative size raises, a non-finite state raises (or with
    ``drop_nonfinite`` is dropped); returns the frame and the number dropped."""
    if _all_good(frame):
        return frame, 0
    nonfinite, negative = _bad_rows(frame)
    if negative.any():
        raise I24Error(_first_bad(path, frame, negative, "a negative"))
    if nonfinite.any():
        if not drop_nonfinite:
            raise I24Error(_first_bad(path, frame, nonfinite, "a non-finite") +
                           "; --drop-nonfinite drops them and counts them")
        return frame.select(~nonfinite), int(nonfinite.sum())
    return frame, 0


def load_truth(path: str | Path, topic: str = TRUTH_TOPIC) -> list[TracksArray]:
    """The truth frames on ``topic`` (exact truth, or the GPS of an instrumented fleet)."""
    path = Path(path)
    reader = BagReader(path)
    truth = [t for _, t in reader.arrays([topic])]
    if reader.problems:
        raise I24Error(f"{reader.problems[0]}; the truth must be whole")
    if not truth:
        raise I24Error(f"{path}: no truth on {topic}")
    return truth


def detections_time_range(path: str | Path) -> tuple[int, int]:
    """First and last stamp (ns) at which the bag holds a detected box: per-camera image
    boxes (``/i24/<cam>/boxes_image``) or fused roadway boxes (``/i24/roadway/boxes``)."""
    path = Path(path)
    manifest = path / "manifest.json"
    if manifest.is_file():   # a scenario or an imported truth names its detections' range
        span = read_json_mapping(manifest, what="manifest").get("detections_range_ns")
        if span:
            try:
                return int(span[0]), int(span[1])
            except (TypeError, ValueError, IndexError, KeyError):
                raise ConfigError(f"expected [first, last] ns, got {span!r}", path=manifest,
                                  key="detections_range_ns") from None
    reader = BagReader(path)
    image = [t for t in reader.topics() if t.endswith("/boxes_image") and "/truth/" not in t]
    stamps = [s for s, _, _, cls, _ in (image_boxes_columns(m.data)
                                        for m in reader.messages(image)) if len(cls)]
    stamps += [boxes.stamp_ns for _, boxes in reader.arrays([ROADWAY_BOXES_TOPIC])
               if len(boxes)]
    if not stamps:
        raise I24Error(f"{path}: no detections (per-camera boxes_image or "
                       f"{ROADWAY_BOXES_TOPIC}) to take the scored time range from")
    return min(stamps), max(stamps)


def scenario_id(bag: str | Path) -> str | None:
    """``name/seed`` of a bag's ``manifest.json`` (a simulated scenario or an imported
    release), or None without one."""
    manifest = Path(bag) / "manifest.json"
    if not manifest.is_file():
        return None
    doc = read_json_mapping(manifest, what="manifest")
    if "id" in doc:
        return str(doc["id"])
    scenario = doc.get("scenario", {})
    if not isinstance(scenario, dict):
        raise ConfigError(f"expected an object, got {type(scenario).__name__}", path=manifest,
                          key="scenario")
    return f"{scenario.get('name', '?')}/seed {doc.get('seed', '?')}"


def check_same_scenario(tracks: str | Path, truth: str | Path, force: bool = False) -> None:
    """Refuse truth from another scenario than the tracks' detections (``source.json``
    beside the tracks, written by ``i24-track``); ``force`` skips the check."""
    source = Path(tracks) / SOURCE_FILE
    if force or not source.is_file():
        return
    made_from = read_json_mapping(source, what="source").get("scenario")
    truth_id = scenario_id(truth)
    if made_from and truth_id and made_from != truth_id:
        raise I24Error(f"{tracks} was tracked on {made_from!r} but {truth} is {truth_id!r}: "
                       "truth of another scenario (--force scores it anyway)")


def write_source(tracks: str | Path, detections: str | Path,
                 extra: dict[str, object] | None = None) -> None:
    """Record in ``tracks/source.json`` which detections a tracks bag was made from."""
    doc = {"detections": str(detections), "scenario": scenario_id(detections), **(extra or {})}
    (Path(tracks) / SOURCE_FILE).write_text(json.dumps(doc, indent=1))


def gps_topic_or_truth(path: str | Path) -> str:
    """GPS truth is on ``/i24/gps/tracks``: a bag's topic to score against in the GPS
    protocol."""
    topics = BagReader(path).topics()
    if GPS_TOPIC in topics:
        return GPS_TOPIC
    raise I24Error(f"{path}: no GPS truth on {GPS_TOPIC} (topics: "
                   f"{', '.join(sorted(topics)) or 'none'})")


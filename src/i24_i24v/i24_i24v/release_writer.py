"""A simulated scenario written in the I-24 Video release's layout (``i24-sim --export-i24v``),
so the whole import path runs on realistic data here.

What each part holds:

* ``hg/reference`` and ``hg/static``: the scenario's reference calibration (the simulated
  annotator's fit; static equals reference: the simulator re-estimates nothing);
* ``hg/dynamic``: the true camera every 10 s (index i = time 10 i s from the origin);
* ``final_detections.npy``: the simulated detections projected with the reference
  homographies, in tracker-step order; times in s from ``origin_ns``;
* ``final_gps.csv`` and ``track/GPS.cpkl``: the instrumented fleet's GPS (with its
  dropouts and bias); ``final_manual.csv``: the fleet's exact positions once a second;
* ``final_redactions.cpkl``: the scenario's privacy masks, over the whole scenario;
* ``video/PXXCXX_<first stamp ns>.mkv``: the rendered frames, each with its millisecond
  timestamp from the camera's first frame.
Times are written relative to ``origin_ns`` (the scenario's start by default), since float
seconds of an epoch-sized clock cannot hold nanoseconds: import with ``--time-origin-ns``.
"""

from __future__ import annotations

import csv
import pickle
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from i24_calib.calibration import Calibration
from i24_i24v.homographies import DYNAMIC_STEP_S
from i24_i24v.layout import side_file
from i24_i24v.video import video_name, write_video
from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.errors import I24Error
from i24_msgs_py.settings import read_json_mapping
from i24_msgs_py.topics import GPS_TOPIC, TRUTH_TOPIC, camera_of_topic, image_topic
from i24_track.batch import roadway_steps

__all__ = ["ReleaseWritten", "write_release"]

_NS = 1_000_000_000
GPS_HEADER = ("id", "State Plane X (ft)", "State Plane Y (ft)", "Roadway X (ft)",
              "Roadway Y (ft)", "Timestamp (s)", "Length (ft)", "Width (ft)", "Height (ft)")
MANUAL_HEADER = ("id", "Roadway X (ft)", "Roadway Y (ft)", "Timestamp (s)", "Length (ft)",
                 "Width (ft)", "Height (ft)")


@dataclass(frozen=True)
class ReleaseWritten:
    """Counts of what :func:`write_release` wrote, and the time origin used."""

    origin_ns: int
    sides: int
    detections: int
    gps_rows: int
    videos: int
    frames: int


def _write_hg(ann: Path, cal: Calibration, truth: np.lib.npyio.NpzFile, origin_ns: int) -> int:
    for kind in ("reference", "static", "dynamic"):
        (ann / "hg" / kind).mkdir(parents=True, exist_ok=True)
    cams = [str(c) for c in truth["camera_ids"]]
    fps, start = float(truth["fps"]), int(truth["start_ns"])
    n_frames = truth["true_p"].shape[1]
    times = np.arange(0, (start - origin_ns) / _NS + n_frames / fps, DYNAMIC_STEP_S)
    frames = np.clip(np.round(((origin_ns - start) / _NS + times) * fps).astype(int), 0,
                     n_frames - 1)
    for side in cal.sides.values():
        for kind in ("reference", "static"):
            np.save(ann / "hg" / kind / side_file("H", side.camera_id, side.direction), side.h)
            np.save(ann / "hg" / kind / side_file("P", side.camera_id, side.direction), side.p)
        ps = truth["true_p"][cams.index(side.camera_id), frames]          # (N, 3, 4)
        hs = np.linalg.inv(ps[:, :, [0, 1, 3]])
        if not side.valid:
            ps, hs = np.full_like(ps, np.nan), np.full_like(hs, np.nan)
        np.save(ann / "hg" / "dynamic" / side_file("H", side.camera_id, side.direction), hs)
        np.save(ann / "hg" / "dynamic" / side_file("P", side.camera_id, side.direction), ps)
    return len(cal.sides)


def _write_detections(ann: Path, bag: Path, cal: Calibration, origin_ns: int) -> int:
    steps = roadway_steps(bag, cal)
    rows = [np.column_stack([(s.box_stamps_ns - origin_ns) / _NS, s.boxes.x, s.boxes.y,
                             s.boxes.length, s.boxes.width, s.boxes.height, s.boxes.classes,
                             s.boxes.confidences]) for s in steps]
    arr = np.concatenate(rows) if rows else np.zeros((0, 8))
    np.save(ann / "final_detections.npy", arr.astype(np.float64))
    return len(arr)


def _gps_rows(frames: list[TracksArray], origin_ns: int) -> np.ndarray:
    """(n, 7): id, x, y, t, l, w, h of every state."""
    parts = [np.column_stack([f.ids.astype(np.float64), f.x, f.y,
                              np.full(len(f), (f.stamp_ns - origin_ns) / _NS), f.length,
                              f.width, f.height]) for f in frames if len(f)]
    return np.concatenate(parts) if parts else np.zeros((0, 7))


def _write_csv(path: Path, header: tuple[str, ...], rows: list[list[object]]) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def _write_truth(ann: Path, bag: Path, cal: Calibration, origin_ns: int) -> int:
    reader = BagReader(bag)
    gps = _gps_rows([t for _, t in reader.arrays([GPS_TOPIC])], origin_ns)
    state, _ = cal.roadway.roadway_to_state(gps[:, 1], gps[:, 2])
    _write_csv(ann / "final_gps.csv", GPS_HEADER,
               [[int(r[0]), float(s[0]), float(s[1]), *map(float, r[1:])]
                for r, s in zip(gps, state, strict=True)])
    fleet = set(gps[:, 0].astype(np.int64).tolist())
    exact = _gps_rows([t.select(np.isin(t.ids.astype(np.int64), list(fleet)))
                       for _, t in reader.arrays([TRUTH_TOPIC])
                       if (t.stamp_ns - origin_ns) % _NS == 0], origin_ns)
    _write_csv(ann / "final_manual.csv", MANUAL_HEADER,
               [[int(r[0]), *map(float, r[1:])] for r in exact])
    by_id: dict[int, dict[str, object]] = {}
    for vid in sorted(fleet):
        r = gps[gps[:, 0] == vid]
        by_id[vid] = {"id": vid, "run": 0, "x": r[:, 1], "y": r[:, 2], "ts": r[:, 3],
                      "l": float(np.median(r[:, 4])), "w": float(np.median(r[:, 5])),
                      "h": float(np.median(r[:, 6]))}
    (ann / "track").mkdir(exist_ok=True)
    (ann / "track" / "GPS.cpkl").write_bytes(pickle.dumps(by_id))
    return len(gps)


def _write_redactions(ann: Path, masks: dict[str, list[list[float]]], t_end_s: float) -> None:
    doc = {cam: [{"points": np.asarray(poly, np.float64), "start": 0.0, "end": t_end_s}]
           for cam, poly in masks.items()}
    (ann / "final_redactions.cpkl").write_bytes(pickle.dumps(doc))


def _write_videos(root: Path, bag: Path, cameras: list[str], progress: bool) -> tuple[int, int]:
    reader = BagReader(bag)
    frames: dict[str, list[tuple[int, np.ndarray]]] = defaultdict(list)
    for raw, msg in tqdm(reader.read([image_topic(c) for c in cameras]), desc="frames",
                         unit="frame", disable=not progress):
        cam = camera_of_topic(raw.topic) or ""
        image = cv2.imdecode(np.asarray(msg.data, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise I24Error(f"{bag}: {raw.topic}: a frame that is not a readable JPEG")
        stamp = int(msg.header.stamp.sec) * _NS + int(msg.header.stamp.nanosec)
        frames[cam].append((stamp, image))
    (root / "video").mkdir(parents=True, exist_ok=True)
    total = 0
    for cam, items in frames.items():
        first = items[0][0]
        if any((s - first) % 1_000_000 for s, _ in items):
            raise I24Error(f"{bag}: {cam}: frame stamps are not whole milliseconds from the "
                           "first; the release's mkv timestamps cannot hold them")
        total += write_video(root / "video" / video_name(cam, first),
                             [((s - first) // 1_000_000, img) for s, img in items])
    return len(frames), total


def write_release(bag: str | Path, out: str | Path, origin_ns: int | None = None,
                  videos: bool = True, progress: bool = True) -> ReleaseWritten:
    """Write the scenario ``bag`` (an ``i24-sim`` output) as a release folder ``out``."""
    bag, out = Path(bag), Path(out)
    if out.exists():
        raise I24Error(f"{out}: exists already; not overwriting")
    if not (bag / "truth.npz").is_file():
        raise I24Error(f"{bag}: not an i24-sim scenario (no truth.npz)")
    cal = Calibration.load(bag / "calibration")
    ann = out / "annotations"
    ann.mkdir(parents=True)
    with np.load(bag / "truth.npz", allow_pickle=False) as truth:
        origin = int(truth["start_ns"]) if origin_ns is None else int(origin_ns)
        sides = _write_hg(ann, cal, truth, origin)
        duration = truth["true_p"].shape[1] / float(truth["fps"])
    n_det = _write_detections(ann, bag, cal, origin)
    n_gps = _write_truth(ann, bag, cal, origin)
    manifest = _manifest(bag)
    _write_redactions(ann, manifest.get("scenario", {}).get("artifacts", {})
                      .get("privacy_masks", {}), duration)
    n_vid, n_frames = _write_videos(out, bag, cal.camera_ids, progress) if videos else (0, 0)
    return ReleaseWritten(origin, sides, n_det, n_gps, n_vid, n_frames)


def _manifest(bag: Path) -> dict[str, Any]:
    path = bag / "manifest.json"
    return read_json_mapping(path, I24Error, "manifest") if path.is_file() else {}

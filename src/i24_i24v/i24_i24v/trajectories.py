"""Trajectories of the release as rows -> the project's per-stamp ``TracksArray`` frames, and
the readers of every file that holds them: ``final_gps.csv``, ``final_manual.csv``,
``track/GPS.cpkl`` (truth) and ``track/<run>_results.cpkl`` (the authors' tracker runs).

Rows are ``(id, t s, x ft, y ft, length, width, height, class, confidence)``; roadway y is
signed (EB positive), so a state's direction is the sign of y; speed is the time derivative
of x along each trajectory.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path
from typing import Any

import numpy as np

from i24_i24v.unpickle import load_pickle
from i24_msgs_py.arrays import TracksArray, TrackStatus
from i24_msgs_py.bag import BagWriter
from i24_msgs_py.errors import I24Error
from i24_track.state_table import frames_from_table

__all__ = ["GPS_COLUMNS", "MANUAL_COLUMNS", "Rows", "frames_from_rows", "read_gps_csv",
           "read_gps_pickle", "read_results_pickle", "write_frames"]

#: Required columns (names compared without case, spaces or the "(ft)" / "(s)" units).
GPS_COLUMNS = ("id", "roadway x", "roadway y", "timestamp", "length", "width", "height")
MANUAL_COLUMNS = GPS_COLUMNS
Rows = dict[str, np.ndarray]
_NS = 1_000_000_000
_FIELDS = ("id", "t", "x", "y", "length", "width", "height", "cls", "conf")


def _norm(name: str) -> str:
    return re.sub(r"\s+", " ", re.sub(r"\(.*?\)", "", name)).strip().lower()


def read_gps_csv(path: Path, columns: tuple[str, ...] = GPS_COLUMNS) -> Rows:
    """``final_gps.csv`` or ``final_manual.csv``; a missing column or a bad value is an error
    naming the file, the column and the line."""
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise I24Error(f"{path}: empty file (no header)")
            index = {_norm(h): k for k, h in enumerate(header)}
            missing = [c for c in columns if c not in index]
            if missing:
                raise I24Error(f"{path}: missing column(s) {', '.join(missing)} (has: "
                               f"{', '.join(header)})")
            cols: dict[str, list[float]] = {c: [] for c in columns}
            for line, row in enumerate(reader, start=2):
                if not row:
                    continue
                for c in columns:
                    try:
                        cols[c].append(float(row[index[c]]))
                    except (IndexError, ValueError):
                        raise I24Error(f"{path}: line {line}: column {c!r} is missing or not "
                                       "a number") from None
    except FileNotFoundError:
        raise I24Error(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise I24Error(f"{path}: not a text (UTF-8) CSV file") from None
    n = len(cols["id"])
    return {"id": np.array(cols["id"], np.int64), "t": np.array(cols["timestamp"]),
            "x": np.array(cols["roadway x"]), "y": np.array(cols["roadway y"]),
            "length": np.array(cols["length"]), "width": np.array(cols["width"]),
            "height": np.array(cols["height"]), "cls": np.zeros(n, np.int64),
            "conf": np.ones(n)}


def _field(obj: dict[str, Any], key: str, where: str) -> np.ndarray:
    if key not in obj:
        raise I24Error(f"{where}: no {key!r} entry")
    return np.asarray(obj[key], dtype=np.float64).ravel()


def read_gps_pickle(path: Path) -> Rows:
    """``track/GPS.cpkl``: ``id -> {id, run, x, y, ts, l, w, h}`` (x, y, ts arrays)."""
    data = load_pickle(path)
    if not isinstance(data, dict):
        raise I24Error(f"{path}: expected a dict id -> trajectory, got {type(data).__name__}")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in _FIELDS}
    for number, (key, traj) in enumerate(data.items()):
        where = f"{path}: trajectory {key!r}"
        if not isinstance(traj, dict):
            raise I24Error(f"{where}: not a dict")
        t = _field(traj, "ts", where)
        n = len(t)
        for name, src in (("x", "x"), ("y", "y")):
            parts[name].append(_field(traj, src, where)[:n])
        for name, src in (("length", "l"), ("width", "w"), ("height", "h")):
            v = _field(traj, src, where)
            parts[name].append(np.resize(v, n) if len(v) in (1, n) else v[:n])
        parts["t"].append(t)
        vid = traj.get("id", key)
        parts["id"].append(np.full(n, int(vid) if isinstance(vid, int | np.integer)
                                   else number, np.int64))
        parts["cls"].append(np.zeros(n, np.int64))
        parts["conf"].append(np.ones(n))
    return {k: np.concatenate(v) if v else np.zeros(0) for k, v in parts.items()}


def read_results_pickle(path: Path) -> Rows:
    """``track/<run>_results.cpkl``: a list of ``(tensor [n, >= 6], int class)`` (or a pair
    whose second item is that list); rows ``time, x, y, length, width, height, <unused>,
    confidence``.  Tracklet k gets id k + 1."""
    data = load_pickle(path)
    if (isinstance(data, tuple | list) and len(data) == 2 and isinstance(data[1], list)
            and not isinstance(data[0], np.ndarray)):
        data = data[1]
    if not isinstance(data, list):
        raise I24Error(f"{path}: expected a list of (tensor, class) tracklets")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in _FIELDS}
    for k, item in enumerate(data):
        arr, cls = (item[0], item[1] if len(item) > 1 else 0) \
            if isinstance(item, tuple | list) else (item, 0)
        arr = np.asarray(arr, np.float64)
        if arr.ndim != 2 or arr.shape[1] < 6:
            raise I24Error(f"{path}: tracklet {k}: shape {arr.shape} is not n x 7 or n x 8")
        n = len(arr)
        for name, col in (("t", 0), ("x", 1), ("y", 2), ("length", 3), ("width", 4),
                          ("height", 5)):
            parts[name].append(arr[:, col])
        parts["conf"].append(arr[:, 7] if arr.shape[1] > 7 else np.ones(n))
        parts["cls"].append(np.full(n, int(np.asarray(cls).ravel()[0]) if np.size(cls) else 0))
        parts["id"].append(np.full(n, k + 1, np.int64))
    return {k: np.concatenate(v) if v else np.zeros(0) for k, v in parts.items()}


def _speeds(ids: np.ndarray, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """dx/dt along each id (rows sorted by id, then time); 0 for a single state."""
    v = np.zeros(len(x))
    if len(x) < 2:
        return v
    same = ids[1:] == ids[:-1]
    dt = np.diff(t)
    fwd = np.where(same & (dt > 0), np.diff(x) / np.where(dt > 0, dt, 1.0), np.nan)
    # each state: the mean of its backward and forward differences where they exist
    back, ahead = np.r_[np.nan, fwd], np.r_[fwd, np.nan]
    count = np.isfinite(back).astype(int) + np.isfinite(ahead)
    total = np.nan_to_num(back) + np.nan_to_num(ahead)
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)


def frames_from_rows(rows: Rows, origin_ns: int = 0, what: str = "trajectories"
                     ) -> list[TracksArray]:
    """One TracksArray per distinct stamp, in time order; non-finite rows are an error."""
    bad = ~np.all([np.isfinite(rows[k]) for k in ("t", "x", "y", "length", "width",
                                                   "height")], axis=0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise I24Error(f"{what}: {int(bad.sum())} rows with a non-finite value (first: id "
                       f"{int(rows['id'][k])} at t = {rows['t'][k]})")
    order = np.lexsort((rows["t"], rows["id"]))
    r = {k: v[order] for k, v in rows.items()}
    n = len(r["id"])
    table = {"ids": r["id"], "x": r["x"], "y": r["y"], "length": r["length"],
             "width": r["width"], "height": r["height"],
             "speed": _speeds(r["id"], r["t"], r["x"]),
             "direction": np.where(r["y"] >= 0, 1, -1), "classes": r["cls"],
             "confidences": r["conf"], "status": np.full(n, TrackStatus.CONFIRMED)}
    return frames_from_table(origin_ns + np.round(r["t"] * _NS).astype(np.int64), table)


def write_frames(path: Path, topic: str, frames: list[TracksArray]) -> int:
    """Write ``frames`` on ``topic`` into a new bag; returns the number written."""
    with BagWriter(path) as writer:
        for f in frames:
            writer.write(topic, f.stamp_ns, f)
    return len(frames)

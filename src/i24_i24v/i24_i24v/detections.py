"""``final_detections.npy`` -> a roadway detection-set bag (one ``RoadwayBoxes`` per time
stamp on ``/i24/roadway/boxes``) that ``i24-track`` and ``i24-bench-trackers`` read.

Rows: ``[time s, x ft, y ft, length, width, height, class, confidence]`` (roadway
coordinates, y signed: EB positive, so a box's direction is the sign of y).  The real file
holds ~10^8 rows, so it is memory-mapped and read in chunks, never whole.  A file not sorted
by time is sorted on the way in by time buckets spilled to disk (each bucket sorted alone,
stable, so rows of one stamp keep the file's order); memory stays bounded by the chunk
size, not the file's length.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_msgs_py.bag import BagWriter
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import ROADWAY_BOXES_TOPIC

__all__ = ["COLUMNS", "DetectionImport", "import_detections", "open_detections", "sorted_rows"]

COLUMNS = ("time", "x", "y", "length", "width", "height", "class", "confidence")
CHUNK_ROWS = 1_000_000
_NS = 1_000_000_000


@dataclass(frozen=True)
class DetectionImport:
    """Rows read, messages written, rows dropped as non-finite, whether a sort was needed,
    and the time range (ns)."""

    rows: int
    messages: int
    dropped: int
    sorted_on_the_way: bool
    first_ns: int
    last_ns: int


def open_detections(path: Path) -> np.ndarray:
    """The file memory-mapped as an (n, 8) array, checked."""
    try:
        arr = np.load(path, mmap_mode="r", allow_pickle=False)
    except FileNotFoundError:
        raise I24Error(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise I24Error(f"{path}: not a numpy array file ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != len(COLUMNS) or arr.dtype.kind not in "fiu":
        raise I24Error(f"{path}: shape {arr.shape} / dtype {arr.dtype} is not n x 8 numbers "
                       f"({', '.join(COLUMNS)})")
    return arr


def _chunks(arr: np.ndarray, rows: int = CHUNK_ROWS) -> Iterator[np.ndarray]:
    for start in range(0, len(arr), rows):
        yield np.asarray(arr[start:start + rows], dtype=np.float64)


def _is_sorted(arr: np.ndarray) -> bool:
    last = -np.inf
    for chunk in _chunks(arr):
        t = chunk[:, 0]
        if len(t) and (t[0] < last or np.any(np.diff(t) < 0)):
            return False
        last = t[-1] if len(t) else last
    return True


def sorted_rows(arr: np.ndarray, rows: int = CHUNK_ROWS, is_sorted: bool | None = None
                ) -> Iterator[np.ndarray]:
    """The rows in time order, chunk by chunk (stable); a sorted file is streamed as is."""
    if _is_sorted(arr) if is_sorted is None else is_sorted:
        yield from _chunks(arr, rows)
        return
    if len(arr) <= rows:                                # small: sort in memory
        whole = np.asarray(arr, np.float64)
        yield whole[np.argsort(whole[:, 0], kind="stable")]
        return
    lo, hi = np.inf, -np.inf
    for chunk in _chunks(arr, rows):
        finite = chunk[np.isfinite(chunk[:, 0]), 0]
        if len(finite):
            lo, hi = min(lo, finite.min()), max(hi, finite.max())
    n_buckets = max(1, -(-len(arr) // rows))
    edges = np.linspace(lo, hi, n_buckets + 1)[1:-1]
    with tempfile.TemporaryDirectory(prefix="i24v-sort-") as tmp:
        files = [open(Path(tmp) / f"{k}.bin", "wb") for k in range(n_buckets)]  # noqa: SIM115
        try:
            for chunk in _chunks(arr, rows):
                bucket = np.searchsorted(edges, chunk[:, 0], side="right")
                for k in np.unique(bucket):
                    files[k].write(chunk[bucket == k].tobytes())
        finally:
            for f in files:
                f.close()
        for k in range(n_buckets):
            part = np.fromfile(Path(tmp) / f"{k}.bin", np.float64).reshape(-1, len(COLUMNS))
            yield part[np.argsort(part[:, 0], kind="stable")]


def _message(rows: np.ndarray, stamp_ns: int) -> RoadwayBoxesArray:
    y = rows[:, 2]
    return RoadwayBoxesArray(
        stamp_ns=stamp_ns, x=rows[:, 1], y=y, length=rows[:, 3], width=rows[:, 4],
        height=rows[:, 5], direction=np.where(y >= 0, 1, -1), classes=rows[:, 6],
        confidences=rows[:, 7], camera_ids=np.full(len(rows), "", dtype=object))


def import_detections(path: Path, out: Path, origin_ns: int = 0,
                      progress: bool = True) -> DetectionImport:
    """Write ``out`` (a bag): one message per distinct time, in time order."""
    arr = open_detections(path)
    was_sorted = _is_sorted(arr)
    n_msgs = dropped = 0
    first = last = None
    carry = np.zeros((0, len(COLUMNS)))
    bar = tqdm(total=len(arr), desc="detections", unit="row", unit_scale=True,
               disable=not progress)
    with BagWriter(out) as writer:
        for chunk in sorted_rows(arr, is_sorted=was_sorted):
            bar.update(len(chunk))
            ok = np.isfinite(chunk).all(axis=1)
            dropped += int((~ok).sum())
            rows = np.concatenate([carry, chunk[ok]])
            if not len(rows):
                continue
            stamps = origin_ns + np.round(rows[:, 0] * _NS).astype(np.int64)
            cut = np.searchsorted(stamps, stamps[-1])    # the last stamp may go on
            bounds = np.flatnonzero(np.diff(stamps[:cut])) + 1
            for a, b in zip(np.r_[0, bounds], np.r_[bounds, cut], strict=True):
                if b > a:
                    writer.write(ROADWAY_BOXES_TOPIC, int(stamps[a]),
                                 _message(rows[a:b], int(stamps[a])))
                    n_msgs += 1
            first = int(stamps[0]) if first is None else first
            carry = rows[cut:]
        if len(carry):
            stamp = origin_ns + int(round(carry[0, 0] * _NS))
            writer.write(ROADWAY_BOXES_TOPIC, stamp, _message(carry, stamp))
            n_msgs += 1
            first = stamp if first is None else first
            last = stamp
    bar.close()
    if first is None:
        raise I24Error(f"{path}: no finite detection rows")
    return DetectionImport(len(arr), n_msgs, dropped, not was_sorted, first, last or first)

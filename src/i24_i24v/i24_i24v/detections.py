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

import mmap
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_msgs_py.bag import BagWriter
from i24_msgs_py.cdr import encode_roadway_columns
from i24_msgs_py.convert import MSG_TYPES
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


def _release(arr: np.ndarray, start_row: int, stop_row: int) -> None:
    """Give the pages of rows [start, stop) of a memory-mapped ``arr`` back to the OS: read
    once, they need not stay resident (the peak RSS then does not grow with the file)."""
    mm = getattr(arr, "_mmap", None)
    if mm is None or not hasattr(mm, "madvise"):
        return
    row = arr.shape[1] * arr.itemsize
    base = int(getattr(arr, "offset", 0)) % mmap.ALLOCATIONGRANULARITY
    lo = (base + start_row * row) // mmap.PAGESIZE * mmap.PAGESIZE
    hi = (base + stop_row * row) // mmap.PAGESIZE * mmap.PAGESIZE
    if hi > lo:
        mm.madvise(mmap.MADV_DONTNEED, lo, hi - lo)


def _chunks(arr: np.ndarray, rows: int = CHUNK_ROWS) -> Iterator[np.ndarray]:
    """(k, 8) float64 blocks of ``arr`` in order (views where it is float64 already)."""
    for start in range(0, len(arr), rows):
        yield np.asarray(arr[start:start + rows], dtype=np.float64)
        _release(arr, start, min(len(arr), start + rows))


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


def _columns(rows: np.ndarray) -> dict[str, np.ndarray]:
    """The message's columns of rows (k, 8); direction is the sign of y (EB positive)."""
    return {"x": rows[:, 1], "y": rows[:, 2], "length": rows[:, 3], "width": rows[:, 4],
            "height": rows[:, 5], "direction": np.where(rows[:, 2] >= 0, 1, -1),
            "classes": rows[:, 6], "confidences": rows[:, 7]}


def _check_values(path: Path, rows: np.ndarray) -> None:
    """Class ids must be integers 0..255, confidences in [0, 1], sizes >= 0 (a few
    reductions per block, not per row)."""
    if not len(rows):
        return
    cls, conf = rows[:, 6], rows[:, 7]
    if cls.min() < 0 or cls.max() > 255 or not np.array_equal(np.floor(cls), cls):
        raise I24Error(f"{path}: column 'class' holds values that are not class ids 0..255")
    if conf.min() < 0 or conf.max() > 1 or rows[:, 3:6].min() < 0:
        raise I24Error(f"{path}: a confidence outside [0, 1] or a negative size")


class _StampWriter:
    """Writes sorted rows as one message per distinct stamp; a stamp whose rows may go on in
    the next block is held back (``carry``) until that block has been seen."""

    def __init__(self, writer: BagWriter, origin_ns: int) -> None:
        self.writer, self.origin_ns = writer, origin_ns
        writer.add_topic(ROADWAY_BOXES_TOPIC, MSG_TYPES[RoadwayBoxesArray])
        self.carry: np.ndarray | None = None
        self.carry_stamp = 0
        self.messages = 0
        self.first: int | None = None

    def _write(self, rows: np.ndarray, stamp: int) -> None:
        self.writer.write_raw(ROADWAY_BOXES_TOPIC, stamp,
                              encode_roadway_columns(stamp, _columns(rows)))
        self.messages += 1
        self.first = stamp if self.first is None else self.first

    def add(self, rows: np.ndarray) -> None:
        """A block of finite rows, in time order, later than every earlier block's."""
        if not len(rows):
            return
        stamps = self.origin_ns + np.round(rows[:, 0] * _NS).astype(np.int64)
        if self.carry is not None:
            k = int(np.searchsorted(stamps, self.carry_stamp, side="right"))
            if k:                                 # the held stamp goes on in this block
                self.carry = np.concatenate([self.carry, rows[:k]])
                rows, stamps = rows[k:], stamps[k:]
            if not len(rows):
                return
            self.flush()
        cut = int(np.searchsorted(stamps, stamps[-1]))     # the last stamp may go on
        bounds = (np.flatnonzero(stamps[1:cut] != stamps[:cut - 1]) + 1 if cut
                  else np.zeros(0, np.int64))
        for a, b in zip(np.r_[0, bounds].tolist(), np.r_[bounds, cut].tolist(), strict=True):
            if b > a:
                self._write(rows[a:b], int(stamps[a]))
        self.carry, self.carry_stamp = rows[cut:], int(stamps[-1])

    def flush(self) -> None:
        if self.carry is not None and len(self.carry):
            self._write(self.carry, self.carry_stamp)
        self.carry = None


def import_detections(path: Path, out: Path, origin_ns: int = 0,
                      progress: bool = True) -> DetectionImport:
    """Write ``out`` (a bag): one message per distinct time, in time order."""
    arr = open_detections(path)
    was_sorted = _is_sorted(arr)
    dropped = 0
    bar = tqdm(total=len(arr), desc="detections", unit="row", unit_scale=True,
               disable=not progress)
    with BagWriter(out) as writer:
        stamped = _StampWriter(writer, origin_ns)
        for chunk in sorted_rows(arr, is_sorted=was_sorted):
            bar.update(len(chunk))
            ok = np.isfinite(chunk).all(axis=1)
            good = chunk if ok.all() else chunk[ok]
            dropped += len(chunk) - len(good)
            _check_values(path, good)
            stamped.add(good)
        last = stamped.carry_stamp
        stamped.flush()
    bar.close()
    if stamped.first is None:
        raise I24Error(f"{path}: no finite detection rows")
    return DetectionImport(len(arr), stamped.messages, dropped, not was_sorted,
                           stamped.first, last)

"""The linking stage on tracks bags: read a tracker's output, link, write the trajectories.

The stage holds the run's states as one table of columns (about 45 bytes a state, so an
instrument hour of ~30 M states takes ~1.4 GB): linking needs every tracklet's two ends and
the smoother every trajectory whole.  Frames are written back on the input's stamps.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import TRACKS_TOPIC
from i24_track.eval_inputs import SOURCE_FILE
from i24_track.eval_stream import stream_frames
from i24_track.kalman import KalmanParams
from i24_track.linking.linker import LinkConfig
from i24_track.linking.relink import LinkResult, link_table
from i24_track.state_table import STATE_COLUMNS, frame_columns, frames_from_table

__all__ = ["LinkRun", "link_bag", "read_table"]

_CHUNK_FRAMES = 2000


@dataclass(frozen=True)
class LinkRun:
    """What :func:`link_bag` did: its :class:`LinkResult`, the frames written and the
    seconds spent reading, linking (links and smoothing) and writing."""

    result: LinkResult
    frames: int
    read_s: float
    link_s: float
    write_s: float


def read_table(path: str | Path, progress: bool = False
               ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Every state of a tracks bag as a table sorted by (id, stamp), and the stamps of its
    frames (checked as ``i24-eval`` checks them: NaN states and a truncated bag refused)."""
    total = BagReader(path).message_counts().get(TRACKS_TOPIC)
    parts: dict[str, list[np.ndarray]] = {k: [] for k in (*STATE_COLUMNS, "stamp_ns")}
    chunk: list[TracksArray] = []
    grid: list[int] = []

    def flush() -> None:
        for k, v in frame_columns(chunk).items():
            parts[k].append(v)
        chunk.clear()

    for frame in tqdm(stream_frames(path, TRACKS_TOPIC), total=total, desc="reading",
                      unit="frame", disable=not progress, mininterval=1.0):
        chunk.append(frame)
        grid.append(frame.stamp_ns)
        if len(chunk) >= _CHUNK_FRAMES:
            flush()
    if chunk:
        flush()
    ids = np.concatenate(parts.pop("ids"))
    stamps = np.concatenate(parts.pop("stamp_ns"))
    order = np.lexsort((stamps, ids))
    table = {"ids": ids[order], "stamp_ns": stamps[order]}
    del ids, stamps
    for k in list(parts):       # one column at a time: the run's states are large
        table[k] = np.concatenate(parts.pop(k))[order]
    return table, np.asarray(grid, np.int64)


def link_bag(tracks: str | Path, out: str | Path, config: LinkConfig | None = None,
             params: KalmanParams | None = None, smooth: bool = True,
             progress: bool = False) -> LinkRun:
    """Link the tracks bag ``tracks`` into a new bag ``out`` (with its ``source.json``,
    marked linked); nothing is left at ``out`` if it fails."""
    tracks, out = Path(tracks), Path(out)
    if out.exists():
        raise I24Error(f"{out}: exists already; not overwriting (remove it or choose "
                       "another)")
    t0 = time.perf_counter()
    table, grid = read_table(tracks, progress)
    t1 = time.perf_counter()
    result = link_table(table, grid, config, params, smooth, progress)
    del table
    t2 = time.perf_counter()
    frames = frames_from_table(result.table["stamp_ns"], result.table, at=grid)
    writer = BagWriter(out)
    done = False
    try:
        for frame in tqdm(frames, desc="writing", unit="frame", disable=not progress,
                          mininterval=1.0):
            writer.write(TRACKS_TOPIC, frame.stamp_ns, frame)
        done = True
    finally:
        writer.close()
        if not done:
            shutil.rmtree(out, ignore_errors=True)
    _write_source(tracks, out, smooth)
    return LinkRun(result, len(frames), t1 - t0, t2 - t1, time.perf_counter() - t2)


def _write_source(tracks: Path, out: Path, smooth: bool) -> None:
    """The input's ``source.json`` (which detections the tracks came from), plus how it
    was linked."""
    source = tracks / SOURCE_FILE
    doc = json.loads(source.read_text()) if source.is_file() else {}
    doc.update({"linked_from": str(tracks), "smoothed": smooth})
    (out / SOURCE_FILE).write_text(json.dumps(doc, indent=1))

"""Evaluation inputs read from bags as streams (an instrument hour: ~40 M states a side,
more than fits beside the metrics): frames decoded a message at a time, truth and tracks
paired by stamp, one median size per track from a single pass.

:func:`frame_pairs` returns the restartable source
:func:`~i24_track.evaluate.stream_evaluation` reads twice; nothing here holds more than the
live tracks' sizes.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cdr import decode_tracks
from i24_msgs_py.errors import FieldError, I24Error
from i24_track.eval_inputs import check_frame
from i24_track.metrics.sizes import SIZES, SizeTable, group_ids, sorted_within

__all__ = ["frame_pairs", "stream_frames", "stream_size_table", "stream_time_range"]

#: Frames gathered before the finished tracks' medians are taken.
_CHUNK_FRAMES = 3000

FramePairs = Callable[[], Iterator[tuple[TracksArray, TracksArray | None]]]


def stream_frames(path: str | Path, topic: str, *, check: bool = True,
                  allow_truncated: bool = False, drop_nonfinite: bool = False,
                  report: dict[str, object] | None = None) -> Iterator[TracksArray]:
    """The ``topic`` frames of a bag, decoded (and with ``check`` checked: the checks and
    errors of :func:`~i24_track.eval_inputs.load_tracks`) one at a time; a truncated bag
    raises at its end unless ``allow_truncated``.  ``report`` receives
    ``dropped_nonfinite`` (states dropped) and ``problems`` (what the reader reported)."""
    path = Path(path)
    reader = BagReader(path)
    seen = dropped = 0
    for raw in reader.messages([topic]):
        try:
            frame = decode_tracks(raw.data)
        except FieldError as exc:
            raise I24Error(f"{path}: {topic} at {raw.log_time_ns} ns: {exc}") from None
        if check:
            frame, n = check_frame(path, frame, drop_nonfinite)
            dropped += n
        seen += 1
        yield frame
    if report is not None:
        report["dropped_nonfinite"] = dropped
        report["problems"] = tuple(reader.problems)
    if reader.problems and not allow_truncated:
        raise I24Error(f"{reader.problems[0]}; refusing to score a partial run "
                       "(--allow-truncated scores what is there)")
    if not seen:
        raise I24Error(f"{path}: no {'tracks' if check else 'truth'} on {topic}")


def stream_time_range(path: str | Path, topic: str) -> tuple[int, int] | None:
    """First and last stamp (ns) of the ``topic`` frames holding any state, from each
    message's length field (nothing decoded), or None."""
    lo = hi = None
    for raw in BagReader(path).messages([topic]):
        data = raw.data
        (n_frame,) = struct.unpack_from("<I", data, 12)
        pos = 16 + n_frame + (-(16 + n_frame - 4) % 4)
        (n,) = struct.unpack_from("<I", data, pos)
        if n:
            stamp = struct.unpack_from("<iI", data, 4)
            t = stamp[0] * 1_000_000_000 + stamp[1]
            lo = t if lo is None else min(lo, t)
            hi = t if hi is None else max(hi, t)
    return None if lo is None else (lo, hi)


def frame_pairs(truth: Callable[[], Iterator[TracksArray]],
                tracks: Callable[[], Iterator[TracksArray]],
                span: tuple[int, int]) -> FramePairs:
    """Each truth frame stamped in ``span`` with the tracker frame of the same stamp (None
    where the tracker wrote none), both streams in stamp order, restartable."""
    lo, hi = span

    def pairs() -> Iterator[tuple[TracksArray, TracksArray | None]]:
        it = tracks()
        pending = next(it, None)
        for gt in truth():
            if not lo <= gt.stamp_ns <= hi:
                continue
            while pending is not None and pending.stamp_ns < gt.stamp_ns:
                pending = next(it, None)
            if pending is not None and pending.stamp_ns == gt.stamp_ns:
                yield gt, pending
                pending = next(it, None)
            else:
                yield gt, None
        for _ in it:     # read to the end: a truncated bag is found either way
            pass

    return pairs


def stream_size_table(frames: Iterator[TracksArray], chunk: int = _CHUNK_FRAMES
                      ) -> SizeTable:
    """One median length, width and height per track id (App. 6.1 rule 5) from one pass,
    holding only the live tracks' sizes: an id is finished (its median taken) once a chunk
    of ``chunk`` frames ends without it in its last frame.  Exact when each id's states
    are consecutive frames (as :class:`~i24_track.frame_stream.FrameStream` writes them);
    an id back after a gap gets the median of its longest run."""
    carry_ids, carry = np.zeros(0, np.int64), np.zeros((0, 3), np.float32)
    done_ids, done_med, done_n = [], [], []
    ids_buf: list[np.ndarray] = []
    size_buf: list[np.ndarray] = []
    last = np.zeros(0, np.int64)
    for k, frame in enumerate(frames, 1):
        ids_buf.append(frame.ids.astype(np.int64))
        size_buf.append(np.column_stack([getattr(frame, s) for s in SIZES]))
        last = ids_buf[-1]
        if k % chunk == 0:
            carry_ids, carry = _settle(carry_ids, carry, ids_buf, size_buf, last,
                                       (done_ids, done_med, done_n))
            ids_buf, size_buf = [], []
    _settle(carry_ids, carry, ids_buf, size_buf, np.zeros(0, np.int64),
            (done_ids, done_med, done_n))
    ids = np.concatenate(done_ids or [np.zeros(0, np.int64)])
    med = np.concatenate(done_med or [np.zeros((0, 3))])
    n = np.concatenate(done_n or [np.zeros(0, np.int64)])
    order = np.lexsort((-n, ids))          # per id, its longest run first
    ids, med = ids[order], med[order]
    first = np.r_[True, ids[1:] != ids[:-1]] if len(ids) else np.zeros(0, bool)
    return SizeTable(ids[first], med[first, 0], med[first, 1], med[first, 2])


def _settle(carry_ids: np.ndarray, carry: np.ndarray, ids_buf: list[np.ndarray],
            size_buf: list[np.ndarray], last: np.ndarray,
            done: tuple[list, list, list]) -> tuple[np.ndarray, np.ndarray]:
    """Take the medians of the ids not in ``last`` (the chunk's last frame); carry the rest."""
    ids = np.concatenate([carry_ids, *ids_buf])
    sizes = np.concatenate([carry, *size_buf]) if size_buf else carry
    live = np.isin(ids, last)
    uniq, med, n = _group_medians(ids[~live], sizes[~live])
    done[0].append(uniq)
    done[1].append(med)
    done[2].append(n)
    return ids[live], sizes[live]


def _group_medians(ids: np.ndarray, values: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per distinct id: the median of each column of ``values`` (float32, as float64: the
    mean of the two middle values) and the count."""
    uniq, inverse = group_ids(ids)
    counts = np.bincount(inverse, minlength=len(uniq))
    starts = np.cumsum(counts) - counts
    med = np.zeros((len(uniq), values.shape[1]))
    for c in range(values.shape[1]):
        ordered = sorted_within(values[:, c].astype(np.float32), inverse)
        med[:, c] = 0.5 * (ordered[starts + (counts - 1) // 2] + ordered[starts + counts // 2])
    return uniq.astype(np.int64), med, counts

"""Evaluation inputs read from bags as streams (an instrument hour: ~40 M states a side,
more than fits beside the metrics): frames decoded a message at a time, truth and tracks
paired by stamp, one median size per track from a single pass.

:func:`frame_pairs` returns the restartable source
:func:`~i24_track.evaluate.stream_evaluation` reads twice; nothing here holds more than the
live tracks' sizes.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagReader
from i24_msgs_py.cdr import decode_tracks
from i24_msgs_py.errors import FieldError, I24Error
from i24_msgs_py.prefetch import prefetch
from i24_track.eval_inputs import check_frame
from i24_track.metrics.keyed import DIRECT_IDS
from i24_track.metrics.sizes import SIZES, SizeTable, group_ids, group_medians

__all__ = ["frame_pairs", "join_by_stamp", "stream_frames", "stream_size_table",
           "stream_time_range"]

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
    for raw in prefetch(reader.messages([topic])):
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
    lo: int | None = None
    hi: int | None = None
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
    return None if lo is None or hi is None else (lo, hi)


def join_by_stamp(truth: Iterable[TracksArray], tracks: Iterator[TracksArray]
                  ) -> Iterator[tuple[TracksArray, TracksArray | None]]:
    """Each truth frame with the tracker frame of the same stamp (None where the tracker
    wrote none), both in stamp order; ``tracks`` is read to its end (a truncated bag is
    found either way)."""
    pending = next(tracks, None)
    for gt in truth:
        while pending is not None and pending.stamp_ns < gt.stamp_ns:
            pending = next(tracks, None)
        if pending is not None and pending.stamp_ns == gt.stamp_ns:
            yield gt, pending
            pending = next(tracks, None)
        else:
            yield gt, None
    for _ in tracks:
        pass


def frame_pairs(truth: Callable[[], Iterator[TracksArray]],
                tracks: Callable[[], Iterator[TracksArray]],
                span: tuple[int, int]) -> FramePairs:
    """Each truth frame stamped in ``span`` with the tracker frame of the same stamp (None
    where the tracker wrote none), both streams in stamp order, restartable."""
    lo, hi = span
    return lambda: join_by_stamp((gt for gt in truth() if lo <= gt.stamp_ns <= hi), tracks())


def stream_size_table(frames: Iterator[TracksArray], chunk: int = _CHUNK_FRAMES
                      ) -> SizeTable:
    """One median length, width and height per track id (App. 6.1 rule 5) from one pass,
    holding only the live tracks' sizes: an id is finished (its median taken) once a chunk
    of ``chunk`` frames ends without it in its last frame.  Exact when each id's states
    are consecutive frames (as :class:`~i24_track.frame_stream.FrameStream` writes them);
    an id back after a gap gets the median of its longest run."""
    carry = _Columns.empty()
    done_ids: list[np.ndarray] = []
    done_med: list[np.ndarray] = []
    done_n: list[np.ndarray] = []
    buf = _Columns.empty()
    for k, frame in enumerate(frames, 1):
        buf.append(frame)
        if k % chunk == 0:
            carry = _settle(carry, buf, np.asarray(frame.ids, np.int64),
                            (done_ids, done_med, done_n))
            buf = _Columns.empty()
    _settle(carry, buf, np.zeros(0, np.int64), (done_ids, done_med, done_n))
    ids = np.concatenate(done_ids or [np.zeros(0, np.int64)])
    med = np.concatenate(done_med or [np.zeros((0, 3))])
    n = np.concatenate(done_n or [np.zeros(0, np.int64)])
    order = np.lexsort((-n, ids))          # per id, its longest run first
    ids, med = ids[order], med[order]
    first = np.r_[True, ids[1:] != ids[:-1]] if len(ids) else np.zeros(0, bool)
    return SizeTable(ids[first], med[first, 0], med[first, 1], med[first, 2])


class _Columns:
    """Track ids (int64) and the size columns (float32) of frames, in pieces."""

    def __init__(self, parts: dict[str, list[np.ndarray]]) -> None:
        self.parts = parts

    @classmethod
    def empty(cls) -> _Columns:
        return cls({k: [] for k in ("ids", *SIZES)})

    def append(self, frame: TracksArray) -> None:
        self.parts["ids"].append(np.asarray(frame.ids).astype(np.int64, copy=False))
        for k in SIZES:
            self.parts[k].append(getattr(frame, k))

    def joined(self) -> dict[str, np.ndarray]:
        """Each column concatenated (ids as int64, sizes as float32)."""
        out = {"ids": np.concatenate([np.zeros(0, np.int64), *self.parts["ids"]])}
        for k in SIZES:
            out[k] = np.concatenate([np.zeros(0, np.float32), *self.parts[k]]) \
                .astype(np.float32, copy=False)
        return out


def _member(ids: np.ndarray, of: np.ndarray) -> np.ndarray:
    """(N,) bool ``np.isin(ids, of)``, by a table where the ids are small."""
    if len(ids) and len(of) and min(ids.min(), of.min()) >= 0 \
            and max(ids.max(), of.max()) < DIRECT_IDS:
        mark = np.zeros(int(max(ids.max(), of.max())) + 1, bool)
        mark[of] = True
        return mark[ids]
    return np.isin(ids, of)


def _settle(carry: _Columns, buf: _Columns, last: np.ndarray,
            done: tuple[list, list, list]) -> _Columns:
    """Take the medians of the ids not in ``last`` (the chunk's last frame); carry the rest."""
    cols = _Columns({k: carry.parts[k] + buf.parts[k] for k in carry.parts}).joined()
    live = _member(cols["ids"], last)
    gone = ~live
    uniq, inverse = group_ids(cols["ids"][gone])
    counts = np.bincount(inverse, minlength=len(uniq))
    med = np.column_stack([group_medians(cols[k][gone], inverse, counts) for k in SIZES]) \
        if len(uniq) else np.zeros((0, len(SIZES)))
    done[0].append(uniq.astype(np.int64))
    done[1].append(med)
    done[2].append(counts)
    return _Columns({k: [v[live]] for k, v in cols.items()})

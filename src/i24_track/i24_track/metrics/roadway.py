"""Truth and tracker frames in roadway coordinates as :class:`StepBatch` es: bird's-eye IoU
(:mod:`i24_track.iou`, the similarity of the seed's App. 6.1 evaluation) of many steps at
once, the same pairs in the same order as :func:`i24_track.iou.pairwise_iou_sparse` per step."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import ConfigError
from i24_track.iou import intervals, pair_iou
from i24_track.metrics.sizes import SIZES, SizeTable
from i24_track.metrics.step_batch import DEFAULT_STEPS_PER_BATCH, StepBatch
from i24_track.metrics.streaming import StepSource

__all__ = ["FIELDS", "FramePair", "FramePairs", "RoadwayChunk", "batch_iou", "flat_frames",
           "footprints", "frame_batches", "paired_frames", "roadway_batches", "roadway_chunks",
           "roadway_source"]

#: A truth frame and the tracker frame of the same stamp (None: no tracker state there).
FramePair = tuple[TracksArray, TracksArray | None]
#: A re-iterable stream of frame pairs: each call returns a fresh iterator.
FramePairs = Callable[[], Iterable[FramePair]]

#: The TracksArray fields the IoU needs (and the ids).
FIELDS = ("ids", "x", "y", "length", "width", "direction")


def paired_frames(truth: Sequence[TracksArray], tracks: Sequence[TracksArray]) -> FramePairs:
    """Each truth frame with the tracker frame of its stamp, as
    :func:`i24_track.evaluate.roadway_sequence` pairs them (the last of equal stamps)."""
    by_stamp = {t.stamp_ns: t for t in tracks}
    return lambda: ((gt, by_stamp.get(gt.stamp_ns)) for gt in truth)


def flat_frames(frames: Sequence[TracksArray | None], x_range: tuple[float, float] | None,
                fields: Sequence[str] = FIELDS) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The frames' states with x in ``x_range`` (None: all), concatenated step after step.

    Returns:
        the ``fields`` (N,) each (dtypes of TracksArray) and the (K + 1,) offsets of each
        frame's states (a None frame: none).
    """
    present = [f for f in frames if f is not None and len(f)]
    sizes = np.array([0 if f is None else len(f) for f in frames], np.int64)
    if present:
        cols = {k: np.concatenate([getattr(f, k) for f in present]) for k in fields}
    else:
        cols = {k: np.zeros(0) for k in fields}
    offsets = np.zeros(len(frames) + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    if x_range is not None:
        lo, hi = x_range
        keep = (cols["x"] >= lo) & (cols["x"] <= hi)
        if not keep.all():
            cols = {k: v[keep] for k, v in cols.items()}
            step = np.repeat(np.arange(len(frames)), sizes)[keep]
            np.cumsum(np.bincount(step, minlength=len(frames)), out=offsets[1:])
    return cols, offsets


def footprints(cols: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
    """``intervals(...)`` of flat states (:func:`flat_frames`)."""
    return intervals(cols["x"], cols["y"], cols["length"], cols["width"], cols["direction"])


def batch_iou(a: tuple[np.ndarray, ...], a_off: np.ndarray, b: tuple[np.ndarray, ...],
              b_off: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per step, every pair of footprints with IoU > 0: ``pairwise_iou_sparse`` of each step,
    its sweep (sort and search, small arrays in cache) per step, the rest for all at once.

    Args:
        a, b: ``intervals(...)`` tuples of (N,) and (M,) footprints, step after step.
        a_off, b_off: (K + 1,) offsets of each step's footprints.
    Returns:
        (i, j, iou): flat indices into a and b and the IoU, ordered by step, then by ``i``,
        then by the x start of ``b`` (the per-step sweep's order).
    """
    a_lo, a_hi, b_lo, b_hi = a[0], a[1], b[0], b[1]
    n_a, n_b = np.diff(a_off), np.diff(b_off)
    longest = np.zeros(len(n_b))            # each step's longest b, as the sweep's window
    has_b = np.flatnonzero(n_b > 0)
    if len(has_b):
        longest[has_b] = np.maximum.reduceat(b_hi - b_lo, b_off[has_b])
    # the window [a_lo - longest, a_hi) of each a, searched among its step's sorted b_lo
    window = np.stack([a_lo - np.repeat(longest, n_a), a_hi])
    bounds = np.zeros((2, len(a_lo)), np.int64)
    order = np.empty(len(b_lo), np.int64)
    a_at, b_at = a_off.tolist(), b_off.tolist()
    for k in np.flatnonzero((n_a > 0) & (n_b > 0)).tolist():    # a loop per step, not per box
        a0, a1, b0, b1 = a_at[k], a_at[k + 1], b_at[k], b_at[k + 1]
        o = np.argsort(b_lo[b0:b1], kind="stable")
        order[b0:b1] = o + b0
        bounds[:, a0:a1] = np.searchsorted(b_lo[b0:b1][o], window[:, a0:a1]) + b0
    start = bounds[0]
    counts = np.maximum(bounds[1] - start, 0)
    i = np.repeat(np.arange(len(a_lo)), counts)
    offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    j = order[np.repeat(start, counts) + offsets]
    # the sweep's test, and overlapping y intervals (the others have IoU 0)
    keep = np.flatnonzero((b_hi[j] > a_lo[i]) & (a[3][i] > b[2][j]) & (b[3][j] > a[2][i]))
    i, j = i[keep], j[keep]
    iou = pair_iou(tuple(v[i] for v in a), tuple(v[j] for v in b))
    pos = iou > 0
    return i[pos], j[pos], iou[pos]


def frame_batches(pairs: Iterable[FramePair], steps_per_batch: int = DEFAULT_STEPS_PER_BATCH
                  ) -> Iterator[list[FramePair]]:
    """Frame pairs in lists of ``steps_per_batch`` (the last one shorter)."""
    if steps_per_batch < 1:
        raise ConfigError(f"steps_per_batch must be >= 1, got {steps_per_batch}")
    buf: list[FramePair] = []
    for pair in pairs:
        buf.append(pair)
        if len(buf) == steps_per_batch:
            yield buf
            buf = []
    if buf:
        yield buf


@dataclass(frozen=True, eq=False)
class RoadwayChunk:
    """Frame pairs of K consecutive steps, flattened, with their bird's-eye IoU pairs.

    Attributes:
        stamps_ns: (K,) int64 stamp of each truth frame.
        gt, tracker: the states' fields (:func:`flat_frames`), truth in the x range, the
            tracker in the x range or all of it (``tracker_clipped``).
        gt_offsets, tracker_offsets: (K + 1,) int64.
        rows, cols, iou: the pairs with IoU > 0 (:func:`batch_iou`).
    """

    stamps_ns: np.ndarray
    gt: dict[str, np.ndarray]
    gt_offsets: np.ndarray
    tracker: dict[str, np.ndarray]
    tracker_offsets: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    iou: np.ndarray
    tracker_clipped: bool

    @classmethod
    def build(cls, pairs: Sequence[FramePair], x_range: tuple[float, float],
              clip_tracker: bool = True, fields: Sequence[str] = FIELDS,
              tracker_sizes: SizeTable | None = None) -> RoadwayChunk:
        """``tracker_sizes``: every tracker state's sizes from this table (one size per
        track, App. 6.1), as if the frames held them."""
        gt, g_off = flat_frames([p[0] for p in pairs], x_range, fields)
        tr, t_off = flat_frames([p[1] for p in pairs], x_range if clip_tracker else None,
                                fields)
        if tracker_sizes is not None:
            tr.update(tracker_sizes.columns(tr["ids"], [k for k in SIZES if k in tr]))
        i, j, iou = batch_iou(footprints(gt), g_off, footprints(tr), t_off)
        stamps = np.array([p[0].stamp_ns for p in pairs], np.int64)
        return cls(stamps, gt, g_off, tr, t_off, i, j, iou, clip_tracker)

    def step_batch(self, x_range: tuple[float, float]) -> StepBatch:
        """The batch the metrics read: both sides in ``x_range`` (as
        :func:`i24_track.evaluate.roadway_sequence`)."""
        tr, t_off, rows, cols, iou = self.tracker, self.tracker_offsets, self.rows, self.cols, \
            self.iou
        if not self.tracker_clipped:
            # the pairs of the clipped tracker states are theirs among all, in the same order
            keep = (tr["x"] >= x_range[0]) & (tr["x"] <= x_range[1])
            if not keep.all():
                step = np.repeat(np.arange(len(t_off) - 1), np.diff(t_off))[keep]
                t_off = np.zeros_like(t_off)
                np.cumsum(np.bincount(step, minlength=len(t_off) - 1), out=t_off[1:])
                tr = {"ids": tr["ids"][keep]}
                ok = keep[cols]
                rows, cols, iou = rows[ok], (np.cumsum(keep) - 1)[cols[ok]], iou[ok]
        return StepBatch(self.gt["ids"].astype(np.int64), self.gt_offsets,
                         tr["ids"].astype(np.int64), t_off, rows, cols, iou)


def roadway_chunks(pairs: Iterable[FramePair], x_range: tuple[float, float],
                   steps_per_batch: int = DEFAULT_STEPS_PER_BATCH, clip_tracker: bool = True,
                   fields: Sequence[str] = FIELDS, tracker_sizes: SizeTable | None = None
                   ) -> Iterator[RoadwayChunk]:
    """Frame pairs as :class:`RoadwayChunk` s of ``steps_per_batch`` steps."""
    for chunk in frame_batches(pairs, steps_per_batch):
        yield RoadwayChunk.build(chunk, x_range, clip_tracker, fields, tracker_sizes)


def roadway_batches(pairs: Iterable[FramePair], x_range: tuple[float, float],
                    steps_per_batch: int = DEFAULT_STEPS_PER_BATCH,
                    tracker_sizes: SizeTable | None = None) -> Iterator[StepBatch]:
    """Frame pairs as batches of ``steps_per_batch`` steps: states with x in ``x_range``
    (both sides, as :func:`i24_track.evaluate.roadway_sequence`), bird's-eye IoU pairs."""
    for chunk in roadway_chunks(pairs, x_range, steps_per_batch, tracker_sizes=tracker_sizes):
        yield chunk.step_batch(x_range)


def roadway_source(frame_pairs: FramePairs, x_range: tuple[float, float],
                   steps_per_batch: int = DEFAULT_STEPS_PER_BATCH,
                   tracker_sizes: SizeTable | None = None) -> StepSource:
    """A :data:`~i24_track.metrics.streaming.StepSource` over re-iterable frame pairs."""
    return lambda: roadway_batches(frame_pairs(), x_range, steps_per_batch, tracker_sizes)

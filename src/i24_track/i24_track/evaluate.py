"""Tracks vs truth in roadway coordinates (seed, App. 6.1): both sampled at the same stamps,
truth clipped to an x range, bird's-eye IoU similarity, then HOTA / CLEAR / identity.

Two evaluators give the same scores (to rounding): :func:`evaluate_tracks` on an in-memory
:class:`~i24_track.metrics.EvalSequence` (the reference), and :func:`stream_scores` on
re-iterable frame pairs, batch after batch, in memory that does not grow with the number of
steps (:mod:`i24_track.metrics.streaming`); :func:`score_tracks` uses the latter."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_track.assignment import sparse_assignment
from i24_track.detection_eval import LAX_IOU
from i24_track.iou import intervals, pairwise_iou_sparse
from i24_track.metrics import EvalSequence, clear_mot, hota, identity
from i24_track.metrics.errors import ERROR_FIELDS, ErrorAccumulator, TrajectoryErrors
from i24_track.metrics.roadway import FramePairs, paired_frames, roadway_chunks, roadway_source
from i24_track.metrics.sizes import SizeTable, median_size_table
from i24_track.metrics.step_batch import DEFAULT_STEPS_PER_BATCH, StepBatch
from i24_track.metrics.streaming import DEFAULT_CACHE_BYTES, StreamScores, evaluate_stream

__all__ = ["LAX_IOU", "RoadwayEvaluation", "SizeTable", "TrackScores", "TrajectoryErrors",
           "evaluate_tracks", "median_size_table", "median_sizes", "paired_frames",
           "recall_per_gt", "roadway_sequence", "score_tracks", "stream_evaluation",
           "stream_scores", "stream_trajectory_errors", "track_scores", "trajectory_errors"]


def _iv(t: TracksArray, sel: np.ndarray) -> tuple[np.ndarray, ...]:
    return intervals(t.x[sel], t.y[sel], t.length[sel], t.width[sel], t.direction[sel])


def median_sizes(frames: Sequence[TracksArray]) -> list[TracksArray]:
    """Every track's length, width and height replaced by its median over the sequence (the
    seed's evaluation protocol: one size per tracklet); :class:`SizeTable` per frame when
    streaming."""
    if not frames:
        return []
    table = median_size_table(frames)
    return [table.apply(f) for f in frames]


def roadway_sequence(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                     x_range: tuple[float, float]) -> EvalSequence:
    """Pair truth and tracker frames by stamp (tracks missing at a stamp: none there)."""
    by_stamp = {t.stamp_ns: t for t in tracks}
    gids, tids, pairs = [], [], []
    lo, hi = x_range
    for gt in truth:
        tr = by_stamp.get(gt.stamp_ns, TracksArray(stamp_ns=gt.stamp_ns))
        g = np.flatnonzero((gt.x >= lo) & (gt.x <= hi))
        t = np.flatnonzero((tr.x >= lo) & (tr.x <= hi))
        gids.append(gt.ids[g].astype(np.int64))
        tids.append(tr.ids[t].astype(np.int64))
        pairs.append(pairwise_iou_sparse(_iv(gt, g), _iv(tr, t)))
    return EvalSequence.from_sparse(gids, tids, pairs)


@dataclass(frozen=True)
class TrackScores:
    """The benchmark's headline numbers of one run."""

    hota: float
    det_a: float
    ass_a: float
    mota: float
    idf1: float
    recall: float
    precision: float
    ids_per_gt: float
    idsw: int = 0
    recall_per_gt: float = 0.0

    def row(self) -> str:
        return (f"HOTA {self.hota:.3f}  DetA {self.det_a:.3f}  AssA {self.ass_a:.3f}  "
                f"MOTA {self.mota:.3f}  IDF1 {self.idf1:.3f}  Recall {self.recall:.3f}  "
                f"Precision {self.precision:.3f}  IDs/GT {self.ids_per_gt:.2f}  "
                f"IDsw {self.idsw}  Recall/GT {self.recall_per_gt:.3f}")


def recall_per_gt(seq: EvalSequence, threshold: float = LAX_IOU) -> float:
    """Mean over truth objects of the fraction of their instants matched (Hungarian, IoU >=
    ``threshold``): the benchmark's per-GPS-object recall."""
    matched = []
    for g, t, (r, c, s) in zip(seq.gt_ids, seq.tracker_ids, seq.pairs, strict=True):
        ok = s >= threshold
        rows, _ = sparse_assignment(r[ok], c[ok], 1.0 - s[ok], len(g), len(t))
        matched.append(g[rows])
    every = np.concatenate([np.asarray(g, np.int64) for g in seq.gt_ids]
                           or [np.zeros(0, np.int64)])
    if not len(every):
        return 0.0
    ids, total = np.unique(every, return_counts=True)
    hits = np.concatenate(matched).astype(np.int64)
    hit = np.bincount(np.searchsorted(ids, hits), minlength=len(ids))
    return float(np.mean(hit / total))


def evaluate_tracks(seq: EvalSequence, threshold: float = LAX_IOU) -> TrackScores:
    """HOTA (alphas 0.05..0.95) and CLEAR / identity at the lax IoU threshold."""
    h = hota(seq).summary()
    c = clear_mot(seq, threshold)
    i = identity(seq, threshold)
    pairs = [np.column_stack([g[r[s >= threshold]], t[c[s >= threshold]]])
             for g, t, (r, c, s) in zip(seq.gt_ids, seq.tracker_ids, seq.pairs, strict=True)]
    both = np.unique(np.concatenate(pairs or [np.zeros((0, 2), np.int64)]), axis=0)
    # distinct tracker ids overlapping each truth vehicle (the benchmark's IDs per GT)
    ids_per_gt = float(np.bincount(both[:, 0]).sum() / len(np.unique(both[:, 0]))) \
        if len(both) else 0.0
    return TrackScores(h["hota"], h["det_a"], h["ass_a"], c.mota, i.idf1, c.recall,
                       c.precision, float(ids_per_gt), c.idsw, recall_per_gt(seq, threshold))


def track_scores(s: StreamScores) -> TrackScores:
    """The headline numbers of a streamed evaluation."""
    h = s.hota.summary()
    return TrackScores(h["hota"], h["det_a"], h["ass_a"], s.clear.mota, s.identity.idf1,
                       s.clear.recall, s.clear.precision, s.ids_per_gt, s.clear.idsw,
                       s.recall_per_gt)


def stream_scores(frame_pairs: FramePairs, x_range: tuple[float, float],
                  threshold: float = LAX_IOU, tracker_sizes: SizeTable | None = None,
                  steps_per_batch: int = DEFAULT_STEPS_PER_BATCH,
                  cache_bytes: int = DEFAULT_CACHE_BYTES) -> TrackScores:
    """``evaluate_tracks(roadway_sequence(truth, tracks, x_range), threshold)``, streamed.

    Args:
        frame_pairs: called for a fresh iterator over (truth frame, tracker frame or None)
            per evaluation step, e.g. :func:`paired_frames` or a reader streaming from disk;
            called a second time only when the contested HOTA edges exceed ``cache_bytes``.
        tracker_sizes: the tracker states' sizes from this table (:func:`median_size_table`,
            App. 6.1), as ``median_sizes(tracks)`` would set them, without new frames.
        steps_per_batch: steps vectorized together (memory ~ one batch's states and pairs).
    """
    source = roadway_source(frame_pairs, x_range, steps_per_batch, tracker_sizes)
    return track_scores(evaluate_stream(source, threshold, cache_bytes))


def score_tracks(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                 x_range: tuple[float, float]) -> TrackScores:
    """The seed's protocol (App. 6.1) in one call: one median size per track, truth clipped
    to ``x_range``, then the scores of :func:`evaluate_tracks` (streamed)."""
    return stream_scores(paired_frames(truth, tracks), x_range,
                         tracker_sizes=median_size_table(tracks))


def trajectory_errors(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                      x_range: tuple[float, float], threshold: float = LAX_IOU
                      ) -> tuple[TrajectoryErrors, dict[int, np.ndarray]]:
    """Errors of the pairs matched per stamp at IoU >= ``threshold`` (truth clipped to
    ``x_range``, every tracker state a candidate; Hungarian on 1 - IoU).

    Returns the means and, per truth id, the (K, 4) rows ``[t_s, dx, dy, dv]`` (for plots).
    """
    return stream_trajectory_errors(paired_frames(truth, tracks), x_range, threshold)


def stream_trajectory_errors(frame_pairs: FramePairs, x_range: tuple[float, float],
                             threshold: float = LAX_IOU, per_vehicle: bool = True,
                             tracker_sizes: SizeTable | None = None,
                             steps_per_batch: int = DEFAULT_STEPS_PER_BATCH
                             ) -> tuple[TrajectoryErrors, dict[int, np.ndarray]]:
    """:func:`trajectory_errors` over re-iterable frame pairs (read once), chunk by chunk;
    ``per_vehicle`` False: no rows kept (an empty dict), memory independent of the steps."""
    acc = ErrorAccumulator(threshold, per_vehicle)
    for chunk in roadway_chunks(frame_pairs(), x_range, steps_per_batch, clip_tracker=False,
                                fields=ERROR_FIELDS, tracker_sizes=tracker_sizes):
        acc.add(chunk)
    return acc.result()


@dataclass(frozen=True, eq=False)
class RoadwayEvaluation:
    """Scores and trajectory errors of one run (:func:`stream_evaluation`)."""

    scores: TrackScores
    errors: TrajectoryErrors
    per_vehicle: dict[int, np.ndarray]


def stream_evaluation(frame_pairs: FramePairs, x_range: tuple[float, float],
                      threshold: float = LAX_IOU, per_vehicle: bool = False,
                      tracker_sizes: SizeTable | None = None,
                      steps_per_batch: int = DEFAULT_STEPS_PER_BATCH,
                      cache_bytes: int = DEFAULT_CACHE_BYTES) -> RoadwayEvaluation:
    """:func:`stream_scores` and :func:`stream_trajectory_errors` (same ``x_range`` and
    ``threshold``) from one reading of the frames, the IoU computed once: all tracker states
    are paired, the scores read the pairs of those in ``x_range``."""
    acc = ErrorAccumulator(threshold, per_vehicle)
    readings: list[bool] = []

    def batches(first: bool) -> Iterator[StepBatch]:
        for chunk in roadway_chunks(frame_pairs(), x_range, steps_per_batch,
                                    clip_tracker=False, fields=ERROR_FIELDS,
                                    tracker_sizes=tracker_sizes):
            if first:
                acc.add(chunk)
            yield chunk.step_batch(x_range)

    def source() -> Iterator[StepBatch]:
        readings.append(True)
        return batches(len(readings) == 1)

    scores = track_scores(evaluate_stream(source, threshold, cache_bytes))
    errors, rows = acc.result()
    return RoadwayEvaluation(scores, errors, rows)

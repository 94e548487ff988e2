"""Tracks vs truth in roadway coordinates (seed, App. 6.1): both sampled at the same stamps,
truth clipped to an x range, bird's-eye IoU similarity, then HOTA / CLEAR / identity."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_track.assignment import sparse_assignment
from i24_track.detection_eval import LAX_IOU
from i24_track.iou import intervals, pairwise_iou_sparse
from i24_track.metrics import EvalSequence, clear_mot, hota, identity

__all__ = ["LAX_IOU", "TrackScores", "evaluate_tracks", "median_sizes", "recall_per_gt",
           "roadway_sequence", "score_tracks"]


def _iv(t: TracksArray, sel: np.ndarray) -> tuple[np.ndarray, ...]:
    return intervals(t.x[sel], t.y[sel], t.length[sel], t.width[sel], t.direction[sel])


def median_sizes(frames: Sequence[TracksArray]) -> list[TracksArray]:
    """Every track's length, width and height replaced by its median over the sequence (the
    seed's evaluation protocol: one size per tracklet)."""
    if not frames:
        return []
    ids = np.concatenate([f.ids for f in frames]).astype(np.int64)
    uniq, inverse = np.unique(ids, return_inverse=True)
    medians = {}
    for name in ("length", "width", "height"):
        values = np.concatenate([getattr(f, name) for f in frames]).astype(np.float64)
        order = np.lexsort((values, inverse))
        starts = np.searchsorted(inverse[order], np.arange(len(uniq)))
        counts = np.bincount(inverse, minlength=len(uniq))
        lo = values[order][starts + (counts - 1) // 2]
        hi = values[order][starts + counts // 2]
        medians[name] = 0.5 * (lo + hi)
    out, offset = [], 0
    for f in frames:
        k = inverse[offset:offset + len(f)]
        offset += len(f)
        out.append(dataclasses.replace(f, **{name: m[k] for name, m in medians.items()}))
    return out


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
    every = np.concatenate([np.asarray(g, np.int64) for g in seq.gt_ids] or [np.zeros(0)])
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


def score_tracks(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                 x_range: tuple[float, float]) -> TrackScores:
    """The seed's protocol (App. 6.1) in one call: one median size per track, truth clipped
    to ``x_range``, then :func:`evaluate_tracks`."""
    return evaluate_tracks(roadway_sequence(truth, median_sizes(tracks), x_range))


@dataclass(frozen=True)
class TrajectoryErrors:
    """Mean absolute errors of matched (track, truth) pairs: x, y (ft), speed (ft/s)."""

    pairs: int
    x: float
    y: float
    speed: float


def trajectory_errors(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                      x_range: tuple[float, float], threshold: float = LAX_IOU
                      ) -> tuple[TrajectoryErrors, dict[int, np.ndarray]]:
    """Errors of the pairs matched per stamp at IoU >= ``threshold``.

    Returns the means and, per truth id, the (K, 4) rows ``[t_s, dx, dy, dv]`` (for plots).
    """
    by_stamp = {t.stamp_ns: t for t in tracks}
    lo, hi = x_range
    per_id: dict[int, list[np.ndarray]] = {}
    rows_all = []
    t0 = truth[0].stamp_ns if truth else 0
    for gt in truth:
        tr = by_stamp.get(gt.stamp_ns)
        if tr is None or len(tr) == 0:
            continue
        g = np.flatnonzero((gt.x >= lo) & (gt.x <= hi))
        i, j, iou = pairwise_iou_sparse(_iv(gt, g), _iv(tr, np.arange(len(tr))))
        ok = iou >= threshold
        r, c = sparse_assignment(i[ok], j[ok], 1 - iou[ok], len(g), len(tr))
        gi = g[r]
        rows = np.column_stack([np.full(len(r), (gt.stamp_ns - t0) / 1e9), tr.x[c] - gt.x[gi],
                                tr.y[c] - gt.y[gi], tr.speed[c] - gt.speed[gi]])
        rows_all.append(rows)
        for k, vid in enumerate(gt.ids[gi].tolist()):
            per_id.setdefault(int(vid), []).append(rows[k])
    data = np.concatenate(rows_all) if rows_all else np.zeros((0, 4))
    means = np.abs(data[:, 1:]).mean(axis=0) if len(data) else np.full(3, np.nan)
    return (TrajectoryErrors(len(data), *map(float, means)),
            {k: np.array(v) for k, v in per_id.items()})

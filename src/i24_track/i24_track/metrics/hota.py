"""HOTA (Luiten et al., IJCV 2021), as TrackEval computes it.

A global alignment score between every truth and tracker id first, then per timestep a
Hungarian match on alignment x similarity; at each alpha in 0.05 .. 0.95 a match counts if
its similarity >= alpha.  DetA = TP / (TP + FN + FP), AssA = mean over TPs of
TPA / (TPA + FNA + FPA), HOTA = sqrt(DetA AssA); reported as the mean over alphas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from i24_track.metrics.sequence import EvalSequence

__all__ = ["ALPHAS", "HotaResult", "hota"]

ALPHAS = np.arange(0.05, 0.99, 0.05)
_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class HotaResult:
    """Per-alpha arrays (19,) and their means (the headline numbers)."""

    hota: np.ndarray
    det_a: np.ndarray
    ass_a: np.ndarray
    det_re: np.ndarray
    det_pr: np.ndarray
    ass_re: np.ndarray
    ass_pr: np.ndarray
    loc_a: np.ndarray
    tp: np.ndarray
    fn: np.ndarray
    fp: np.ndarray

    def summary(self) -> dict[str, float]:
        """Means over alphas, plus HOTA(0) and LocA(0) at the smallest alpha."""
        out = {name: float(np.mean(getattr(self, name))) for name in
               ("hota", "det_a", "ass_a", "det_re", "det_pr", "ass_re", "ass_pr", "loc_a")}
        out["hota_0"] = float(self.hota[0])
        out["loc_a_0"] = float(self.loc_a[0])
        return out


def hota(seq: EvalSequence) -> HotaResult:
    """HOTA and its sub-metrics of one sequence."""
    n_a = len(ALPHAS)
    tp, fn, fp = np.zeros(n_a), np.zeros(n_a), np.zeros(n_a)
    loc = np.zeros(n_a)
    if seq.num_tracker_dets == 0 or seq.num_gt_dets == 0:
        fn[:], fp[:] = seq.num_gt_dets, seq.num_tracker_dets
        return _finish(tp, fn, fp, loc, [np.zeros((0, 0))] * n_a, np.zeros(0), np.zeros(0))
    potential = np.zeros((seq.num_gt_ids, seq.num_tracker_ids))
    gt_count = np.zeros((seq.num_gt_ids, 1))
    tr_count = np.zeros((1, seq.num_tracker_ids))
    for g, t, s in zip(seq.gt_ids, seq.tracker_ids, seq.similarity, strict=True):
        denom = s.sum(0)[None] + s.sum(1)[:, None] - s
        sim_iou = np.zeros_like(s)
        ok = denom > _EPS
        sim_iou[ok] = s[ok] / denom[ok]
        potential[g[:, None], t[None]] += sim_iou
        gt_count[g] += 1
        tr_count[0, t] += 1
    alignment = potential / (gt_count + tr_count - potential)
    matches = [np.zeros_like(potential) for _ in range(n_a)]
    for g, t, s in zip(seq.gt_ids, seq.tracker_ids, seq.similarity, strict=True):
        if len(g) == 0 or len(t) == 0:
            fn += len(g)
            fp += len(t)
            continue
        score = alignment[g[:, None], t[None]] * s
        rows, cols = linear_sum_assignment(-score)
        for a, alpha in enumerate(ALPHAS):
            ok = s[rows, cols] >= alpha - _EPS
            r, c = rows[ok], cols[ok]
            tp[a] += len(r)
            fn[a] += len(g) - len(r)
            fp[a] += len(t) - len(r)
            if len(r):
                loc[a] += s[r, c].sum()
                matches[a][g[r], t[c]] += 1
    return _finish(tp, fn, fp, loc, matches, gt_count, tr_count)


def _finish(tp: np.ndarray, fn: np.ndarray, fp: np.ndarray, loc: np.ndarray,
            matches: list[np.ndarray], gt_count: np.ndarray, tr_count: np.ndarray) -> HotaResult:
    n_a = len(tp)
    ass_a, ass_re, ass_pr = np.zeros(n_a), np.zeros(n_a), np.zeros(n_a)
    for a, m in enumerate(matches):
        if m.size == 0:
            continue
        ass_a[a] = (m * (m / np.maximum(1, gt_count + tr_count - m))).sum() / max(1, tp[a])
        ass_re[a] = (m * (m / np.maximum(1, gt_count))).sum() / max(1, tp[a])
        ass_pr[a] = (m * (m / np.maximum(1, tr_count))).sum() / max(1, tp[a])
    loc_a = np.maximum(1e-10, loc) / np.maximum(1e-10, tp)
    det_re = tp / np.maximum(1, tp + fn)
    det_pr = tp / np.maximum(1, tp + fp)
    det_a = tp / np.maximum(1, tp + fn + fp)
    return HotaResult(np.sqrt(det_a * ass_a), det_a, ass_a, det_re, det_pr, ass_re, ass_pr,
                      loc_a, tp, fn, fp)

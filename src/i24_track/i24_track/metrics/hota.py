"""HOTA (Luiten et al., IJCV 2021), as TrackEval computes it, on sparse similarities.

A global alignment score between every truth and tracker id first, then per timestep the
matching maximizing alignment x similarity; at each alpha in 0.05 .. 0.95 a match counts if
its similarity >= alpha.  DetA = TP / (TP + FN + FP), AssA = mean over TPs of
TPA / (TPA + FNA + FPA), HOTA = sqrt(DetA AssA); reported as the mean over alphas.
Pair statistics are accumulated sparse (COO sums), never as num_gt x num_tracker matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from i24_track.assignment import max_weight_assignment
from i24_track.metrics.sequence import EvalSequence

__all__ = ["ALPHAS", "HotaResult", "hota", "hota_from_counts"]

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


def _pair_sum(gi: np.ndarray, ti: np.ndarray, v: np.ndarray, shape: tuple[int, int]
              ) -> sparse.csr_matrix:
    return sparse.coo_matrix((v, (gi, ti)), shape=shape).tocsr()


def hota(seq: EvalSequence) -> HotaResult:
    """HOTA and its sub-metrics of one sequence."""
    n_a = len(ALPHAS)
    tp, fn, fp, loc = (np.zeros(n_a) for _ in range(4))
    shape = (seq.num_gt_ids, seq.num_tracker_ids)
    gt_count = np.bincount(np.concatenate([*seq.gt_ids, np.zeros(0, np.int64)]),
                           minlength=seq.num_gt_ids).astype(float)
    tr_count = np.bincount(np.concatenate([*seq.tracker_ids, np.zeros(0, np.int64)]),
                           minlength=seq.num_tracker_ids).astype(float)
    if seq.num_tracker_dets == 0 or seq.num_gt_dets == 0:
        fn[:], fp[:] = seq.num_gt_dets, seq.num_tracker_dets
        return hota_from_counts(tp, fn, fp, loc, [None] * n_a, gt_count, tr_count)
    # global alignment from the per-step "IoU of similarities"
    gi_all, ti_all, v_all = [], [], []
    for g, t, (r, c, s) in zip(seq.gt_ids, seq.tracker_ids, seq.pairs, strict=True):
        row_sum = np.bincount(r, weights=s, minlength=len(g))
        col_sum = np.bincount(c, weights=s, minlength=len(t))
        denom = row_sum[r] + col_sum[c] - s
        ok = denom > _EPS
        gi_all.append(g[r[ok]])
        ti_all.append(t[c[ok]])
        v_all.append(s[ok] / denom[ok])
    potential = _pair_sum(np.concatenate(gi_all), np.concatenate(ti_all),
                          np.concatenate(v_all), shape)
    pot = potential.tocoo()
    align = sparse.coo_matrix((pot.data / (gt_count[pot.row] + tr_count[pot.col] - pot.data),
                               (pot.row, pot.col)), shape=shape).tocsr()
    # Every timestep's matching at once: rows and columns offset per step, so components never
    # span two steps (the matching of each step is independent of the others).
    n_g = np.array([len(g) for g in seq.gt_ids])
    n_t = np.array([len(t) for t in seq.tracker_ids])
    g_off = np.concatenate([[0], np.cumsum(n_g)])
    t_off = np.concatenate([[0], np.cumsum(n_t)])
    steps = np.repeat(np.arange(seq.num_timesteps), [len(p[0]) for p in seq.pairs])
    rows = np.concatenate([p[0] for p in seq.pairs]) + g_off[steps]
    cols = np.concatenate([p[1] for p in seq.pairs]) + t_off[steps]
    sims = np.concatenate([p[2] for p in seq.pairs])
    gid_flat = np.concatenate(seq.gt_ids)
    tid_flat = np.concatenate(seq.tracker_ids)
    score = np.asarray(align[gid_flat[rows], tid_flat[cols]]).ravel() * sims
    k = max_weight_assignment(rows, cols, score, int(n_g.sum()), int(n_t.sum()))
    mg, mt, ms = gid_flat[rows[k]], tid_flat[cols[k]], sims[k]
    n_gt, n_tr = float(n_g.sum()), float(n_t.sum())
    counts = []
    for a, alpha in enumerate(ALPHAS):
        ok = ms >= alpha - _EPS
        tp[a] = ok.sum()
        fn[a] = n_gt - tp[a]
        fp[a] = n_tr - tp[a]
        loc[a] = ms[ok].sum()
        counts.append(_pair_sum(mg[ok], mt[ok], np.ones(int(ok.sum())), shape).tocoo()
                      if ok.any() else None)
    return hota_from_counts(tp, fn, fp, loc, counts, gt_count, tr_count)


def hota_from_counts(tp: np.ndarray, fn: np.ndarray, fp: np.ndarray, loc: np.ndarray,
                     counts: list, gt_count: np.ndarray, tr_count: np.ndarray) -> HotaResult:
    """HOTA from the per-alpha (19,) TP, FN, FP and summed similarity of the matches, and per
    alpha the matched-pair counts (a COO matrix over (truth id, tracker id), or None), given
    each id's number of timesteps."""
    n_a = len(tp)
    ass_a, ass_re, ass_pr = np.zeros(n_a), np.zeros(n_a), np.zeros(n_a)
    for a, m in enumerate(counts):
        if m is None or m.nnz == 0:
            continue
        x, gc, tc = m.data, gt_count[m.row], tr_count[m.col]
        ass_a[a] = (x * x / np.maximum(1, gc + tc - x)).sum() / max(1, tp[a])
        ass_re[a] = (x * x / np.maximum(1, gc)).sum() / max(1, tp[a])
        ass_pr[a] = (x * x / np.maximum(1, tc)).sum() / max(1, tp[a])
    loc_a = np.maximum(1e-10, loc) / np.maximum(1e-10, tp)
    det_re = tp / np.maximum(1, tp + fn)
    det_pr = tp / np.maximum(1, tp + fp)
    det_a = tp / np.maximum(1, tp + fn + fp)
    return HotaResult(np.sqrt(det_a * ass_a), det_a, ass_a, det_re, det_pr, ass_re, ass_pr,
                      loc_a, tp, fn, fp)

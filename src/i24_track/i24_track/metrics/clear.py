"""CLEAR MOT (Bernardin & Stiefelhagen 2008) with the MOTChallenge conventions TrackEval uses.

Per timestep, pairs with similarity >= threshold (0.5 for MOTChallenge boxes) are matched by
the Hungarian algorithm, continuing last timestep's matches first (a bonus of 1000); an
identity switch is a truth id matched to another tracker id than the one it was last
matched to.  MT / ML: tracked in > 80 % / < 20 % of its timesteps.  Fragmentations are
counted two ways: TrackEval's (times a truth track is picked up again after a gap) and
py-motmetrics' (times a tracked truth id goes missing inside its tracked span).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from i24_track.metrics.sequence import EvalSequence

__all__ = ["ClearResult", "clear_mot"]

_EPS = np.finfo(float).eps
_CONTINUE_BONUS = 1000.0


@dataclass(frozen=True)
class ClearResult:
    """CLEAR MOT counts and scores (MOTP is the mean similarity of matches)."""

    tp: int
    fn: int
    fp: int
    idsw: int
    mt: int
    pt: int
    ml: int
    frag: int
    frag_motmetrics: int
    motp_sum: float
    num_gt_ids: int

    @property
    def mota(self) -> float:
        return (self.tp - self.fp - self.idsw) / max(1, self.tp + self.fn)

    @property
    def motp(self) -> float:
        return self.motp_sum / max(1, self.tp)

    @property
    def recall(self) -> float:
        return self.tp / max(1, self.tp + self.fn)

    @property
    def precision(self) -> float:
        return self.tp / max(1, self.tp + self.fp)

    def summary(self) -> dict[str, float]:
        return {"mota": self.mota, "motp": self.motp, "recall": self.recall,
                "precision": self.precision, "tp": self.tp, "fn": self.fn, "fp": self.fp,
                "idsw": self.idsw, "mt": self.mt, "pt": self.pt, "ml": self.ml,
                "frag": self.frag}


def clear_mot(seq: EvalSequence, threshold: float = 0.5) -> ClearResult:
    """CLEAR MOT of one sequence at a similarity threshold."""
    n = seq.num_gt_ids
    tp = fn = fp = idsw = 0
    motp_sum = 0.0
    gt_count, matched_count, frag_count = np.zeros(n), np.zeros(n), np.zeros(n)
    prev_id = np.full(n, np.nan)        # last tracker id each truth id was matched to
    prev_step = np.full(n, np.nan)      # tracker id matched at the previous timestep
    matched_flags: list[list[bool]] = [[] for _ in range(n)]
    for g, t, s in zip(seq.gt_ids, seq.tracker_ids, seq.similarity, strict=True):
        if len(g) == 0:
            fp += len(t)
            continue
        if len(t) == 0:  # as TrackEval: the previous-timestep matches carry over
            fn += len(g)
            gt_count[g] += 1
            for gi in g:
                matched_flags[gi].append(False)
            continue
        score = _CONTINUE_BONUS * (t[None] == prev_step[g[:, None]]) + s
        score[s < threshold - _EPS] = 0
        rows, cols = linear_sum_assignment(-score)
        ok = score[rows, cols] > _EPS
        rows, cols = rows[ok], cols[ok]
        m_gt, m_tr = g[rows], t[cols]
        before = prev_id[m_gt]
        idsw += int(np.sum(~np.isnan(before) & (m_tr != before)))
        gt_count[g] += 1
        matched_count[m_gt] += 1
        not_tracked_before = np.isnan(prev_step)
        prev_id[m_gt] = m_tr
        prev_step[:] = np.nan
        prev_step[m_gt] = m_tr
        frag_count += not_tracked_before & ~np.isnan(prev_step)
        matched = set(m_gt.tolist())
        for gi in g:
            matched_flags[gi].append(gi in matched)
        tp += len(m_gt)
        fn += len(g) - len(m_gt)
        fp += len(t) - len(m_gt)
        motp_sum += float(s[rows, cols].sum())
    present = gt_count > 0
    ratio = matched_count[present] / gt_count[present]
    mt = int(np.sum(ratio > 0.8))
    pt = int(np.sum(ratio >= 0.2)) - mt
    frag = int(np.sum(frag_count[frag_count > 0] - 1))
    return ClearResult(tp, fn, fp, idsw, mt, pt, n - mt - pt, frag,
                       _motmetrics_fragmentations(matched_flags), motp_sum, n)


def _motmetrics_fragmentations(flags: list[list[bool]]) -> int:
    """Transitions tracked -> missed between each truth id's first and last tracked step."""
    total = 0
    for seq in flags:
        f = np.array(seq, dtype=bool)
        hit = np.flatnonzero(f)
        if len(hit) == 0:
            continue
        span = f[hit[0]:hit[-1] + 1]
        total += int(np.sum(span[:-1] & ~span[1:]))
    return total

"""CLEAR MOT (Bernardin & Stiefelhagen 2008) with the MOTChallenge conventions TrackEval uses.

Per timestep, pairs with similarity >= threshold (0.5 for MOTChallenge boxes) are matched to
maximize similarity, continuing last timestep's matches first (a bonus of 1000); an identity
switch is a truth id matched to another tracker id than the one it was last matched to.
MT / ML: tracked in > 80 % / < 20 % of its timesteps.  Fragmentations are counted two ways:
TrackEval's (times a truth track is picked up again after a gap) and py-motmetrics' (times a
tracked truth id goes missing inside its tracked span).  Sparse throughout.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from i24_track.assignment import max_weight_assignment
from i24_track.metrics.sequence import EvalSequence

__all__ = ["CONTINUE_BONUS", "ClearResult", "clear_matches", "clear_mot"]

_EPS = np.finfo(float).eps
#: Score bonus that makes continuing last timestep's match win over any similarity.
CONTINUE_BONUS = 1000.0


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


def clear_matches(seq: EvalSequence, threshold: float = 0.5
                  ) -> Iterator[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """CLEAR's matching, step by step: ``(step, matched truth ids, their tracker ids, their
    similarities)`` for every step with both truth and tracker entries (the others keep the
    previous such step's matches for the continuation bonus, as TrackEval)."""
    prev_step = np.full(seq.num_gt_ids, np.nan)   # tracker id matched at the last such step
    for step, (g, t, (r, c, s)) in enumerate(zip(seq.gt_ids, seq.tracker_ids, seq.pairs,
                                                 strict=True)):
        if len(g) == 0 or len(t) == 0:
            continue
        ok = s >= threshold - _EPS
        r, c, s = r[ok], c[ok], s[ok]
        score = CONTINUE_BONUS * (t[c] == prev_step[g[r]]) + s
        k = max_weight_assignment(r, c, score, len(g), len(t))
        m_gt, m_tr = g[r[k]], t[c[k]]
        prev_step[:] = np.nan
        prev_step[m_gt] = m_tr
        yield step, m_gt, m_tr, s[k]


def clear_mot(seq: EvalSequence, threshold: float = 0.5) -> ClearResult:
    """CLEAR MOT of one sequence at a similarity threshold."""
    n = seq.num_gt_ids
    tp = fn = fp = idsw = 0
    motp_sum = 0.0
    gt_count, matched_count, frag_count = np.zeros(n), np.zeros(n), np.zeros(n)
    prev_id = np.full(n, np.nan)        # last tracker id each truth id was matched to
    tracked = np.zeros(n, bool)         # matched at the previous effective step
    last_seen_step = np.full(n, -1)     # for py-motmetrics' fragmentations
    missing_since_tracked = np.zeros(n, bool)
    frag_mm = 0
    matches = clear_matches(seq, threshold)
    upcoming = next(matches, None)
    for step, (g, t) in enumerate(zip(seq.gt_ids, seq.tracker_ids, strict=True)):
        if len(g) == 0:
            fp += len(t)
            continue
        if len(t) == 0:  # as TrackEval: the previous-timestep matches carry over
            fn += len(g)
            gt_count[g] += 1
            missing_since_tracked[g[last_seen_step[g] >= 0]] = True
            continue
        assert upcoming is not None and upcoming[0] == step
        _, m_gt, m_tr, sims = upcoming
        upcoming = next(matches, None)
        before = prev_id[m_gt]
        idsw += int(np.sum(~np.isnan(before) & (m_tr != before)))
        gt_count[g] += 1
        matched_count[m_gt] += 1
        prev_id[m_gt] = m_tr
        now = np.zeros(n, bool)
        now[m_gt] = True
        frag_count += ~tracked & now
        tracked = now
        # py-motmetrics: a miss inside the tracked span, counted when tracking resumes
        frag_mm += int(missing_since_tracked[m_gt].sum())
        missing_since_tracked[m_gt] = False
        last_seen_step[m_gt] = step
        unmatched = np.setdiff1d(g, m_gt)
        missing_since_tracked[unmatched[last_seen_step[unmatched] >= 0]] = True
        tp += len(m_gt)
        fn += len(g) - len(m_gt)
        fp += len(t) - len(m_gt)
        motp_sum += float(sims.sum())
    present = gt_count > 0
    ratio = matched_count[present] / gt_count[present]
    mt = int(np.sum(ratio > 0.8))
    pt = int(np.sum(ratio >= 0.2)) - mt
    frag = int(np.sum(frag_count[frag_count > 0] - 1))
    return ClearResult(tp, fn, fp, idsw, mt, pt, n - mt - pt, frag, frag_mm, motp_sum, n)

"""Identity metrics (Ristani et al. 2016): IDF1, IDP, IDR from the one-to-one assignment of
truth ids to tracker ids that maximizes the number of identity true positives (IDTP: steps
where both are present with similarity >= threshold).  Sparse throughout."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from i24_track.assignment import max_weight_assignment
from i24_track.metrics.sequence import EvalSequence

__all__ = ["IdentityResult", "identity"]

_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class IdentityResult:
    idtp: int
    idfn: int
    idfp: int

    @property
    def idf1(self) -> float:
        return self.idtp / max(1, self.idtp + 0.5 * self.idfp + 0.5 * self.idfn)

    @property
    def idp(self) -> float:
        return self.idtp / max(1, self.idtp + self.idfp)

    @property
    def idr(self) -> float:
        return self.idtp / max(1, self.idtp + self.idfn)

    def summary(self) -> dict[str, float]:
        return {"idf1": self.idf1, "idp": self.idp, "idr": self.idr, "idtp": self.idtp,
                "idfn": self.idfn, "idfp": self.idfp}


def identity(seq: EvalSequence, threshold: float = 0.5) -> IdentityResult:
    """IDF1 and friends of one sequence."""
    gi, ti = [], []
    for g, t, (r, c, s) in zip(seq.gt_ids, seq.tracker_ids, seq.pairs, strict=True):
        ok = s >= threshold - _EPS
        gi.append(g[r[ok]])
        ti.append(t[c[ok]])
    gi_all = np.concatenate(gi) if gi else np.zeros(0, np.int64)
    ti_all = np.concatenate(ti) if ti else np.zeros(0, np.int64)
    counts = sparse.coo_matrix((np.ones(len(gi_all)), (gi_all, ti_all)),
                               shape=(seq.num_gt_ids, seq.num_tracker_ids)).tocsr().tocoo()
    k = max_weight_assignment(counts.row, counts.col, counts.data, seq.num_gt_ids,
                              seq.num_tracker_ids)
    idtp = int(counts.data[k].sum())
    return IdentityResult(idtp, seq.num_gt_dets - idtp, seq.num_tracker_dets - idtp)

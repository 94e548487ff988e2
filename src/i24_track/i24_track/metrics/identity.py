"""Identity metrics (Ristani et al. 2016): IDF1, IDP, IDR from the one-to-one assignment of
truth ids to tracker ids that maximizes the number of identity true positives (IDTP: steps
where both are present with similarity >= threshold)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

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
    potential = np.zeros((seq.num_gt_ids, seq.num_tracker_ids))
    for g, t, s in zip(seq.gt_ids, seq.tracker_ids, seq.similarity, strict=True):
        hit = s >= threshold - _EPS
        rows, cols = np.nonzero(hit)
        np.add.at(potential, (g[rows], t[cols]), 1)
    if potential.size:
        rows, cols = linear_sum_assignment(-potential)
        idtp = int(potential[rows, cols].sum())
    else:
        idtp = 0
    return IdentityResult(idtp, seq.num_gt_dets - idtp, seq.num_tracker_dets - idtp)

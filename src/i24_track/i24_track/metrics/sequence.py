"""The input of every metric: ids present at each timestep and their similarity, kept
sparse (only pairs with similarity > 0), so an hour of a 500-vehicle road fits in memory."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.errors import FieldError

__all__ = ["EvalSequence", "Pairs"]

#: One timestep's non-zero similarities: (rows into gt_ids, cols into tracker_ids, values).
Pairs = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True, eq=False)
class EvalSequence:
    """Truth and tracker ids per timestep with their pairwise similarity in [0, 1].

    Attributes:
        gt_ids: per timestep, (G_t,) int truth ids, renumbered 0..num_gt_ids-1.
        tracker_ids: per timestep, (T_t,) int tracker ids, renumbered 0..num_tracker_ids-1.
        pairs: per timestep, the non-zero entries of the (G_t, T_t) similarity.
        num_gt_ids, num_tracker_ids: numbers of distinct ids.
    """

    gt_ids: tuple[np.ndarray, ...]
    tracker_ids: tuple[np.ndarray, ...]
    pairs: tuple[Pairs, ...]
    num_gt_ids: int
    num_tracker_ids: int

    @classmethod
    def from_raw(cls, gt_ids: Sequence[np.ndarray], tracker_ids: Sequence[np.ndarray],
                 similarity: Sequence[np.ndarray]) -> EvalSequence:
        """From dense (G_t, T_t) similarity matrices and arbitrary ids."""
        pairs = []
        for t, (g, h, s) in enumerate(zip(gt_ids, tracker_ids, similarity, strict=True)):
            s = np.asarray(s, np.float64).reshape(len(g), len(h))
            r, c = np.nonzero(s)
            pairs.append((r, c, s[r, c]))
            del t
        return cls.from_sparse(gt_ids, tracker_ids, pairs)

    @classmethod
    def from_sparse(cls, gt_ids: Sequence[np.ndarray], tracker_ids: Sequence[np.ndarray],
                    pairs: Sequence[Pairs]) -> EvalSequence:
        """From sparse similarities; ids are renumbered to 0..N-1 (sorted by value).

        Raises:
            ValueError: lengths differ, a pair indexes outside its timestep, or an id appears
                twice in one timestep.
        """
        if not len(gt_ids) == len(tracker_ids) == len(pairs):
            raise FieldError("gt_ids, tracker_ids and similarity", "need one entry per timestep")
        none = [np.zeros(0, np.int64)]
        gt_all = np.unique(np.concatenate([np.asarray(g, np.int64) for g in gt_ids] or none))
        tr_all = np.unique(np.concatenate([np.asarray(t, np.int64) for t in tracker_ids]
                                          or none))
        gts, trs, out = [], [], []
        for t, (g, h, (r, c, v)) in enumerate(zip(gt_ids, tracker_ids, pairs, strict=True)):
            g, h = np.asarray(g, np.int64), np.asarray(h, np.int64)
            for name, ids in (("truth", g), ("tracker", h)):
                if len(np.unique(ids)) != len(ids):
                    raise FieldError(f"timestep {t}", f"duplicate {name} ids")
            r, c, v = np.asarray(r, np.int64), np.asarray(c, np.int64), np.asarray(v, float)
            if len(r) and (r.max() >= len(g) or c.max() >= len(h)):
                raise FieldError(f"timestep {t}", "a similarity pair indexes outside the ids")
            keep = v > 0
            gts.append(np.searchsorted(gt_all, g))
            trs.append(np.searchsorted(tr_all, h))
            out.append((r[keep], c[keep], v[keep]))
        return cls(tuple(gts), tuple(trs), tuple(out), len(gt_all), len(tr_all))

    @property
    def num_timesteps(self) -> int:
        return len(self.gt_ids)

    @property
    def num_gt_dets(self) -> int:
        return int(sum(len(g) for g in self.gt_ids))

    @property
    def num_tracker_dets(self) -> int:
        return int(sum(len(t) for t in self.tracker_ids))

    def dense(self, t: int) -> np.ndarray:
        """Timestep ``t``'s (G_t, T_t) similarity matrix."""
        s = np.zeros((len(self.gt_ids[t]), len(self.tracker_ids[t])))
        r, c, v = self.pairs[t]
        s[r, c] = v
        return s

    def to_trackeval(self) -> dict[str, object]:
        """The dict TrackEval's metric classes take (for peer comparisons)."""
        return {"num_timesteps": self.num_timesteps, "num_gt_ids": self.num_gt_ids,
                "num_tracker_ids": self.num_tracker_ids, "num_gt_dets": self.num_gt_dets,
                "num_tracker_dets": self.num_tracker_dets, "gt_ids": list(self.gt_ids),
                "tracker_ids": list(self.tracker_ids),
                "similarity_scores": [self.dense(t) for t in range(self.num_timesteps)]}

"""The input of every metric: ids present at each timestep and their similarity."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["EvalSequence"]


@dataclass(frozen=True, eq=False)
class EvalSequence:
    """Truth and tracker ids per timestep with their pairwise similarity in [0, 1].

    Attributes:
        gt_ids: per timestep, (G_t,) int truth ids, renumbered 0..num_gt_ids-1.
        tracker_ids: per timestep, (T_t,) int tracker ids, renumbered 0..num_tracker_ids-1.
        similarity: per timestep, (G_t, T_t) float similarity (IoU).
        num_gt_ids, num_tracker_ids: numbers of distinct ids.
    """

    gt_ids: tuple[np.ndarray, ...]
    tracker_ids: tuple[np.ndarray, ...]
    similarity: tuple[np.ndarray, ...]
    num_gt_ids: int
    num_tracker_ids: int

    @classmethod
    def from_raw(cls, gt_ids: Sequence[np.ndarray], tracker_ids: Sequence[np.ndarray],
                 similarity: Sequence[np.ndarray]) -> EvalSequence:
        """Renumber arbitrary ids to 0..N-1 (in order of first appearance sorted by value).

        Raises:
            ValueError: lengths differ, a similarity matrix has the wrong shape, or an id
                appears twice in one timestep.
        """
        if not len(gt_ids) == len(tracker_ids) == len(similarity):
            raise ValueError("gt_ids, tracker_ids and similarity need one entry per timestep")
        gt_all = np.unique(np.concatenate([np.asarray(g, np.int64) for g in gt_ids] or [[]]))
        tr_all = np.unique(np.concatenate([np.asarray(t, np.int64) for t in tracker_ids]
                                          or [[]]))
        gts, trs, sims = [], [], []
        for t, (g, h, s) in enumerate(zip(gt_ids, tracker_ids, similarity, strict=True)):
            g, h = np.asarray(g, np.int64), np.asarray(h, np.int64)
            s = np.asarray(s, np.float64).reshape(len(g), len(h))
            for name, ids in (("truth", g), ("tracker", h)):
                if len(np.unique(ids)) != len(ids):
                    raise ValueError(f"timestep {t}: duplicate {name} ids")
            gts.append(np.searchsorted(gt_all, g))
            trs.append(np.searchsorted(tr_all, h))
            sims.append(s)
        return cls(tuple(gts), tuple(trs), tuple(sims), len(gt_all), len(tr_all))

    @property
    def num_timesteps(self) -> int:
        return len(self.gt_ids)

    @property
    def num_gt_dets(self) -> int:
        return int(sum(len(g) for g in self.gt_ids))

    @property
    def num_tracker_dets(self) -> int:
        return int(sum(len(t) for t in self.tracker_ids))

    def to_trackeval(self) -> dict[str, object]:
        """The dict TrackEval's metric classes take (for peer comparisons)."""
        return {"num_timesteps": self.num_timesteps, "num_gt_ids": self.num_gt_ids,
                "num_tracker_ids": self.num_tracker_ids, "num_gt_dets": self.num_gt_dets,
                "num_tracker_dets": self.num_tracker_dets, "gt_ids": list(self.gt_ids),
                "tracker_ids": list(self.tracker_ids),
                "similarity_scores": list(self.similarity)}

"""The Oracle: the shared Kalman tracker on the same fused detections, but association by
truth (the ``oracle`` cascade policy).  Each box takes the identity of the truth vehicle it
overlaps most at its stamp (IoU >= phi_min, the preset's solver), unmatched boxes are
dropped, and a box updates the track of its vehicle.  Everything but the association is
the other trackers' (filter, NMS, t_max), so it bounds what any association can achieve on
a detection set."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.iou import intervals, pairwise_iou_sparse
from i24_track.step import Step
from i24_track.trackers.cascades import Cascade, Matching, TrackerView
from i24_track.trackers.config import TrackerConfig
from i24_track.trackers.policies import CASCADES, SOLVERS

__all__ = ["OracleCascade"]

_NO_ID = -1


@CASCADES.register("oracle")
class OracleCascade(Cascade):
    """Association by the ``truth`` tracks (TracksArray per stamp; required).

    Track ids are the truth ids; a vehicle whose track ended (longer than t_max unseen)
    continues the same trajectory when it is seen again (``reuses_ids``)."""

    reuses_ids = True

    def __init__(self, config: TrackerConfig, truth: Iterable[TracksArray] | None = None
                 ) -> None:
        super().__init__(config)
        if truth is None:
            raise I24Error(f"tracker {config.name}: the oracle tracker needs the truth tracks")
        self._truth = {t.stamp_ns: t for t in truth}
        self._solve = SOLVERS.get(config.solver, f"tracker {config.name}: ")

    def label(self, step: Step) -> np.ndarray:
        """(N,) int64 truth id of each box (``-1``: none overlaps it by ``min_iou``)."""
        b = step.boxes
        out = np.full(len(b), _NO_ID, np.int64)
        for stamp in np.unique(step.box_stamps_ns).tolist():   # a loop per camera stamp
            rows = np.flatnonzero(step.box_stamps_ns == stamp)
            gt = self._truth.get(int(stamp), TracksArray(stamp_ns=int(stamp)))
            i, j, iou = pairwise_iou_sparse(
                intervals(b.x[rows], b.y[rows], b.length[rows], b.width[rows],
                          b.direction[rows]),
                intervals(gt.x, gt.y, gt.length, gt.width, gt.direction))
            keep = (iou >= self.config.min_iou) & (b.direction[rows][i] == gt.direction[j])
            r, c = self._solve(i[keep], j[keep], 1 - iou[keep], len(rows), len(gt))
            out[rows[r]] = gt.ids[c].astype(np.int64)
        return out

    def match(self, tracker: TrackerView, step: Step) -> Matching:
        """Boxes to the tracks of their vehicles; boxes of untracked vehicles start tracks
        (``box_ids``: their truth ids)."""
        labels = self.label(step)
        labelled = np.flatnonzero(labels != _NO_ID)
        tracker.drop("unmatched", len(step) - len(labelled))
        want = labels[labelled]
        ids = tracker.tracks.ids
        order = np.argsort(ids, kind="stable")
        if len(order) == 0:
            return Matching(order, order, labelled, labels)
        pos = np.minimum(np.searchsorted(ids[order], want), len(order) - 1)
        known = ids[order][pos] == want
        return Matching(order[pos[known]], labelled[known], labelled[~known], labels)

    def births(self, tracker: TrackerView, step: Step, matching: Matching
               ) -> tuple[np.ndarray, np.ndarray | None]:
        """Every labelled box of an untracked vehicle, with its truth id."""
        assert matching.box_ids is not None
        return matching.unmatched, matching.box_ids[matching.unmatched]

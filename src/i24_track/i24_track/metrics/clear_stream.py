"""CLEAR MOT accumulated batch after batch, equal to :func:`i24_track.metrics.clear.clear_mot`
on the whole sequence.

Per timestep the matching continues last timestep's matches first (a bonus), so it is
sequential; but an edge whose truth and tracker entries have no other edge is matched
whatever the bonus, and those are nearly all of them.  They are matched for the whole batch
at once; only the steps holding a contested component are solved one by one, in order.
Identity switches and both fragmentation counts are then read off a (truth id x step) grid of
the batch's matches, row by row, with a carried state per truth id (last match, its
effective step, missing since tracked): memory grows with the number of ids, not of steps.
"""

from __future__ import annotations

import numpy as np

from i24_track.assignment import max_weight_assignment
from i24_track.metrics.clear import CONTINUE_BONUS, ClearResult
from i24_track.metrics.step_batch import DenseBatch

__all__ = ["GRID_CELLS_PER_ENTRY", "ClearAccumulator"]

_EPS = np.finfo(float).eps
_NEVER = -(2**62)                 # "no effective step yet"
_ABSENT, _UNMATCHED = -2, -1      # grid cells: truth id not there / there but not matched
_MOSTLY_TRACKED = 0.8             # MT: matched in > 80 % of its timesteps
_MOSTLY_LOST = 0.2                # ML: matched in < 20 %
#: A batch whose (truth ids x steps) grid exceeds this many cells per truth entry (or
#: _GRID_MIN_CELLS) is split into fewer steps at a time.
GRID_CELLS_PER_ENTRY = 4
_GRID_MIN_CELLS = 2**16


class ClearAccumulator:
    """CLEAR counts over batches of one sequence at a similarity threshold.

    An effective step is one with both truth and tracker entries: a step missing either
    keeps the previous effective step's matches for the continuation bonus (as TrackEval).
    """

    def __init__(self, threshold: float = 0.5) -> None:
        self.threshold = float(threshold)
        self._eff = 0                      # effective steps so far
        self.tp = self.idsw = self.frag_mm = 0
        self.motp_sum = 0.0
        self._prev_id = np.zeros(0, np.int64)     # last tracker matched per truth id, -1
        self._last_eff = np.zeros(0, np.int64)    # effective step of that match
        self._missing = np.zeros(0, bool)         # present unmatched since its last match
        self._matched = np.zeros(0, np.int64)     # steps matched per truth id
        self._starts = np.zeros(0, np.int64)      # TrackEval: times (re)started

    def _grow(self, n: int) -> None:
        have = len(self._prev_id)
        if n <= have:
            return
        size = max(n, 2 * have)
        for name, fill in (("_prev_id", -1), ("_last_eff", _NEVER), ("_missing", False),
                           ("_matched", 0), ("_starts", 0)):
            old = getattr(self, name)
            new = np.full(size, fill, old.dtype)
            new[:have] = old
            setattr(self, name, new)

    def add(self, d: DenseBatch, num_gt_ids: int) -> None:
        """Accumulate one batch (``num_gt_ids``: dense truth ids known so far)."""
        self._grow(num_gt_ids)
        k = d.batch.num_steps
        if k > 1 and len(d.gt_uniq) * k > max(_GRID_MIN_CELLS, GRID_CELLS_PER_ENTRY * len(d.gt)):
            self.add(d.steps(0, k // 2), num_gt_ids)
            self.add(d.steps(k // 2, k), num_gt_ids)
            return
        b = d.batch
        n_g, n_t = np.diff(b.gt_offsets), np.diff(b.tracker_offsets)
        eff = (n_g > 0) & (n_t > 0)
        eff_idx = self._eff + np.cumsum(eff) - 1
        first_eff = self._eff
        self._eff += int(eff.sum())
        ok = b.sims >= self.threshold - _EPS
        r, c, s = b.rows[ok], b.cols[ok], b.sims[ok]
        match, match_s = np.full(len(d.gt), _UNMATCHED, np.int32), np.zeros(len(d.gt))
        lone = b.lone_among(ok)
        match[r[lone]], match_s[r[lone]] = d.tracker[c[lone]], s[lone]
        grid = np.full((len(d.gt_uniq), k), _ABSENT, np.int32)
        grid[d.gt_local, d.gt_step] = match
        rest = np.flatnonzero(~lone)
        if len(rest):
            # the previous effective step of each step (-1: before the batch)
            prev_col = np.r_[-1, np.maximum.accumulate(np.where(eff, np.arange(k), -1))[:-1]]
            step = d.gt_step[r[rest]]
            for block in np.split(rest, np.flatnonzero(np.diff(step)) + 1):
                col = int(d.gt_step[r[block[0]]])
                rb, cb, sb = r[block], c[block], s[block]
                g = d.gt[rb]
                if prev_col[col] >= 0:
                    prev = grid[d.gt_local[rb], prev_col[col]]
                else:
                    prev = np.where(self._last_eff[g] == eff_idx[col] - 1, self._prev_id[g],
                                    _UNMATCHED)
                score = CONTINUE_BONUS * (d.tracker[cb] == prev) + sb
                sel = max_weight_assignment(rb - b.gt_offsets[col],
                                            cb - b.tracker_offsets[col], score,
                                            int(n_g[col]), int(n_t[col]))
                match[rb[sel]], match_s[rb[sel]] = d.tracker[cb[sel]], sb[sel]
                grid[d.gt_local[rb[sel]], col] = d.tracker[cb[sel]]
        self.tp += int(np.count_nonzero(match >= 0))
        self.motp_sum += float(match_s[match >= 0].sum())
        self._tally(d.gt_uniq, grid, eff, eff_idx, first_eff)

    def _tally(self, gid: np.ndarray, grid: np.ndarray, eff: np.ndarray, eff_idx: np.ndarray,
               first_eff: int) -> None:
        """Switches, fragmentations and the carried state from the (U, K) grid of matches.

        Only "events" need a look: matched cells whose left neighbour differs (or in the first
        column).  A cell continuing its neighbour's match is no switch, no (re)start and no
        resumption; and before an event, the row's last match is the previous event's."""
        if not grid.size:
            return
        hit = grid >= 0
        matched = np.count_nonzero(hit, axis=1)
        self._matched[gid] += matched
        idle = gid[matched == 0]
        self._missing[idle] |= self._prev_id[idle] >= 0
        event = hit.copy()
        event[:, 1:] &= grid[:, 1:] != grid[:, :-1]
        rows, cols = np.nonzero(event)             # row-major: by truth id, then step
        if not len(rows):
            return
        tm, gm = grid[rows, cols], gid[rows]
        new = np.r_[True, rows[1:] != rows[:-1]]
        prior = self._prev_id[gm]
        before = np.where(new, prior, np.r_[_UNMATCHED, tm[:-1]])
        self.idsw += int(np.sum((before >= 0) & (before != tm)))
        # TrackEval's fragmentations: (re)starts, not matched at the previous effective step
        prev_col = np.r_[-1, np.maximum.accumulate(np.where(eff, np.arange(len(eff)), -1))[:-1]]
        pc = prev_col[cols]
        was = np.where(pc >= 0, grid[rows, np.maximum(pc, 0)] >= 0,
                       self._last_eff[gm] == first_eff - 1)
        np.add.at(self._starts, gm[~was], 1)
        # py-motmetrics': an unmatched presence between two matches of the same truth id
        waiting = np.cumsum(grid == _UNMATCHED, axis=1)
        at = waiting[rows, cols]
        gap = at - np.where(new, 0, np.r_[0, at[:-1]])
        resumed = np.where(new, (prior >= 0) & (self._missing[gm] | (gap > 0)), gap > 0)
        self.frag_mm += int(resumed.sum())
        # carry: the last match of each row with one
        rows_hit = np.flatnonzero(matched)
        last_col = grid.shape[1] - 1 - np.argmax(hit[rows_hit, ::-1], axis=1)
        g = gid[rows_hit]
        self._prev_id[g] = grid[rows_hit, last_col]
        self._last_eff[g] = eff_idx[last_col]
        self._missing[g] = waiting[rows_hit, -1] > waiting[rows_hit, last_col]

    def result(self, gt_count: np.ndarray, num_gt_dets: int, num_tracker_dets: int
               ) -> ClearResult:
        """The scores, given each dense truth id's number of timesteps (n,) (all > 0)."""
        n = len(gt_count)
        self._grow(n)
        matched, starts = self._matched[:n], self._starts[:n]
        present = gt_count > 0
        ratio = matched[present] / gt_count[present]
        mt = int(np.sum(ratio > _MOSTLY_TRACKED))
        pt = int(np.sum(ratio >= _MOSTLY_LOST)) - mt
        frag = int(np.sum(starts[starts > 0] - 1))
        return ClearResult(self.tp, num_gt_dets - self.tp, num_tracker_dets - self.tp,
                           self.idsw, mt, pt, n - mt - pt, frag, self.frag_mm, self.motp_sum, n)

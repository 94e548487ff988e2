"""Consecutive timesteps flattened into one set of arrays: the unit a streaming evaluator
reads (:mod:`i24_track.metrics.streaming`), so per-step work is vectorized across steps."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from i24_msgs_py.errors import ConfigError
from i24_track.metrics.sequence import EvalSequence, Pairs

__all__ = ["DEFAULT_STEPS_PER_BATCH", "DenseBatch", "StepBatch", "sequence_batches"]

#: 10 s at 10 Hz: ~50 k states per side for 500 concurrent vehicles, a few MB per batch
#: (small enough to stay in cache, large enough to amortize the per-batch work).
DEFAULT_STEPS_PER_BATCH = 100


def _int64(name: str, value: np.ndarray) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != 1 or (arr.size and not np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"StepBatch.{name}: need a 1-D integer array, got {arr.dtype} "
                         f"{arr.shape}")
    return arr.astype(np.int64, copy=False)


def _offsets(name: str, value: np.ndarray, total: int) -> np.ndarray:
    off = _int64(name, value)
    if len(off) < 1 or off[0] != 0 or off[-1] != total or np.any(np.diff(off) < 0):
        raise ValueError(f"StepBatch.{name}: need 0 = o[0] <= ... <= o[-1] = {total}")
    return off


@dataclass(frozen=True, eq=False)
class StepBatch:
    """K consecutive timesteps: ids present at each and their non-zero similarities.

    Attributes:
        gt_ids: (G,) int64 truth ids (any values), step after step; step k's are
            ``gt_ids[gt_offsets[k]:gt_offsets[k + 1]]``.
        gt_offsets: (K + 1,) int64.
        tracker_ids, tracker_offsets: the same for tracker ids, (T,) and (K + 1,).
        rows: (P,) int64 indices into ``gt_ids``; cols: (P,) int64 into ``tracker_ids``, of the
            same step; pairs ordered by step.
        sims: (P,) float64 similarity, finite and > 0 (in (0, 1] for IoU).
    Arrays are taken as given (not copied) and never written.

    Raises:
        ValueError: inconsistent shapes or offsets, a pair across steps or out of order,
            a similarity not finite and > 0.
    """

    gt_ids: np.ndarray
    gt_offsets: np.ndarray
    tracker_ids: np.ndarray
    tracker_offsets: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    sims: np.ndarray

    def __post_init__(self) -> None:
        gt, tr = _int64("gt_ids", self.gt_ids), _int64("tracker_ids", self.tracker_ids)
        g_off = _offsets("gt_offsets", self.gt_offsets, len(gt))
        t_off = _offsets("tracker_offsets", self.tracker_offsets, len(tr))
        if len(g_off) != len(t_off):
            raise ValueError("StepBatch: gt_offsets and tracker_offsets differ in steps")
        rows, cols = _int64("rows", self.rows), _int64("cols", self.cols)
        sims = np.asarray(self.sims, np.float64)
        if not len(rows) == len(cols) == len(sims) or sims.ndim != 1:
            raise ValueError("StepBatch: rows, cols and sims need one entry per pair")
        if len(rows):
            if rows.min() < 0 or rows.max() >= len(gt) or cols.min() < 0 \
                    or cols.max() >= len(tr):
                raise ValueError("StepBatch: a pair indexes outside the ids")
            step = np.searchsorted(g_off, rows, side="right") - 1
            if np.any(step != np.searchsorted(t_off, cols, side="right") - 1) \
                    or np.any(np.diff(step) < 0):
                raise ValueError("StepBatch: pairs must stay within a step, in step order")
            if not np.all((sims > 0) & np.isfinite(sims)):
                raise ValueError("StepBatch: similarities must be finite and > 0")
        for name, arr in (("gt_ids", gt), ("gt_offsets", g_off), ("tracker_ids", tr),
                          ("tracker_offsets", t_off), ("rows", rows), ("cols", cols),
                          ("sims", sims)):
            object.__setattr__(self, name, arr)

    @property
    def num_steps(self) -> int:
        return len(self.gt_offsets) - 1

    @cached_property
    def lone(self) -> np.ndarray:
        """(P,) bool: pairs whose truth and tracker entries have no other pair (a component of
        one edge, matched by any assignment)."""
        return (np.bincount(self.rows, minlength=len(self.gt_ids))[self.rows] == 1) & \
            (np.bincount(self.cols, minlength=len(self.tracker_ids))[self.cols] == 1)

    def lone_among(self, keep: np.ndarray) -> np.ndarray:
        """(M,) bool: which of the pairs ``keep`` (a (P,) mask) are lone among those pairs."""
        lone = self.lone[keep]
        # a pair not lone overall shares its entries only with pairs not lone overall
        idx = np.flatnonzero(keep)[~lone]
        if len(idx):
            r, c = self.rows[idx], self.cols[idx]
            _, ri, rn = np.unique(r, return_inverse=True, return_counts=True)
            _, ci, cn = np.unique(c, return_inverse=True, return_counts=True)
            lone[~lone] = (rn[ri] == 1) & (cn[ci] == 1)
        return lone

    def gt_step(self) -> np.ndarray:
        """(G,) step index (0..K-1) of each truth entry."""
        return np.repeat(np.arange(self.num_steps), np.diff(self.gt_offsets))

    def tracker_step(self) -> np.ndarray:
        """(T,) step index (0..K-1) of each tracker entry."""
        return np.repeat(np.arange(self.num_steps), np.diff(self.tracker_offsets))

    @classmethod
    def from_steps(cls, gt_ids: Sequence[np.ndarray], tracker_ids: Sequence[np.ndarray],
                   pairs: Sequence[Pairs]) -> StepBatch:
        """From per-step ids and step-local sparse similarities (zeros dropped)."""
        if not len(gt_ids) == len(tracker_ids) == len(pairs):
            raise ValueError("gt_ids, tracker_ids and pairs need one entry per timestep")
        n_g = np.array([len(g) for g in gt_ids], np.int64)
        n_t = np.array([len(t) for t in tracker_ids], np.int64)
        g_off = np.concatenate([[0], np.cumsum(n_g)]).astype(np.int64)
        t_off = np.concatenate([[0], np.cumsum(n_t)]).astype(np.int64)
        n_p = [len(p[0]) for p in pairs]
        step = np.repeat(np.arange(len(pairs)), n_p)
        empty = np.zeros(0, np.int64)
        rows = np.concatenate([np.asarray(p[0], np.int64) for p in pairs] or [empty])
        cols = np.concatenate([np.asarray(p[1], np.int64) for p in pairs] or [empty])
        sims = np.concatenate([np.asarray(p[2], np.float64) for p in pairs] or [np.zeros(0)])
        keep = sims > 0
        return cls(np.concatenate([np.asarray(g, np.int64) for g in gt_ids] or [empty]), g_off,
                   np.concatenate([np.asarray(t, np.int64) for t in tracker_ids] or [empty]),
                   t_off, (rows + g_off[step])[keep], (cols + t_off[step])[keep], sims[keep])


def _local(dense: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Dense ids renumbered 0..u-1 within a batch (monotone): (local ids, their dense ids)."""
    mark = np.zeros(n, bool)
    mark[dense] = True
    uniq = np.flatnonzero(mark)
    local_of = np.zeros(n, np.int64)
    local_of[uniq] = np.arange(len(uniq))
    return local_of[dense], uniq


@dataclass(frozen=True, eq=False)
class DenseBatch:
    """A :class:`StepBatch` with its ids as dense indices, as the accumulators read it.

    Attributes:
        batch: the batch (offsets, pairs).
        gt, tracker: (G,), (T,) int64 dense ids (0..n-1 over the whole sequence).
        gt_local, tracker_local: (G,), (T,) the same renumbered 0..u-1 within the batch, in
            the order of the dense ids.
        gt_uniq, tracker_uniq: (u,) the dense id of each local id (ascending).
        gt_step: (G,) step index of each truth entry.
    """

    batch: StepBatch
    gt: np.ndarray
    tracker: np.ndarray
    gt_local: np.ndarray
    tracker_local: np.ndarray
    gt_uniq: np.ndarray
    tracker_uniq: np.ndarray
    gt_step: np.ndarray

    @classmethod
    def build(cls, batch: StepBatch, gt: np.ndarray, tracker: np.ndarray, num_gt_ids: int,
              num_tracker_ids: int) -> DenseBatch:
        """From the batch and the dense id of each of its entries."""
        if len(gt) != len(batch.gt_ids) or len(tracker) != len(batch.tracker_ids):
            raise ValueError("DenseBatch: one dense id per entry of the batch")
        gl, gu = _local(gt, num_gt_ids)
        tl, tu = _local(tracker, num_tracker_ids)
        return cls(batch, gt, tracker, gl, tl, gu, tu, batch.gt_step())

    def steps(self, start: int, stop: int) -> DenseBatch:
        """Steps ``start..stop-1`` only."""
        b = self.batch
        g0, g1 = b.gt_offsets[start], b.gt_offsets[stop]
        t0, t1 = b.tracker_offsets[start], b.tracker_offsets[stop]
        pair_step = np.searchsorted(b.gt_offsets, b.rows, side="right") - 1
        p0, p1 = np.searchsorted(pair_step, [start, stop])
        part = StepBatch(b.gt_ids[g0:g1], b.gt_offsets[start:stop + 1] - g0,
                         b.tracker_ids[t0:t1], b.tracker_offsets[start:stop + 1] - t0,
                         b.rows[p0:p1] - g0, b.cols[p0:p1] - t0, b.sims[p0:p1])
        top_g = int(self.gt_uniq[-1]) + 1 if len(self.gt_uniq) else 0
        top_t = int(self.tracker_uniq[-1]) + 1 if len(self.tracker_uniq) else 0
        return DenseBatch.build(part, self.gt[g0:g1], self.tracker[t0:t1], top_g, top_t)


def sequence_batches(seq: EvalSequence, steps_per_batch: int = DEFAULT_STEPS_PER_BATCH
                     ) -> Iterator[StepBatch]:
    """An in-memory sequence as batches of ``steps_per_batch`` steps (for peers and tests)."""
    if steps_per_batch < 1:
        raise ConfigError(f"steps_per_batch must be >= 1, got {steps_per_batch}")
    for k in range(0, seq.num_timesteps, steps_per_batch):
        part = slice(k, k + steps_per_batch)
        yield StepBatch.from_steps(seq.gt_ids[part], seq.tracker_ids[part], seq.pairs[part])

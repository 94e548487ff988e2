"""Streaming evaluation: HOTA, CLEAR, identity, recall per truth id and tracker ids per truth
id of a sequence read as batches of steps, in memory that grows with the number of ids and
id pairs, not with the number of steps.  Equal (to rounding) to
:func:`~i24_track.metrics.hota.hota`, :func:`~i24_track.metrics.clear.clear_mot`,
:func:`~i24_track.metrics.identity.identity` on the whole sequence.

HOTA matches each step by alignment x similarity, the alignment summed over the whole
sequence (Luiten et al. 2021), so it takes two passes.  Pass 1 accumulates what is global
(per id its number of steps; per (truth, tracker) pair HOTA's summed "IoU of similarities"
and its steps above the threshold, for identity and IDs per truth id), runs CLEAR
(:class:`~i24_track.metrics.clear_stream.ClearAccumulator`) and the recall matching, and
settles every HOTA match no alignment can change: an edge whose truth and tracker entries
have no other edge.  Pass 2 matches the contested rest with the final alignment, from the
edges pass 1 kept if they fit ``cache_bytes``, else by reading the source again.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from i24_msgs_py.errors import FieldError
from i24_track.assignment import max_weight_assignment, sparse_assignment
from i24_track.metrics.clear import ClearResult
from i24_track.metrics.clear_stream import ClearAccumulator
from i24_track.metrics.hota import ALPHAS, HotaResult, hota_from_counts
from i24_track.metrics.identity import IdentityResult
from i24_track.metrics.keyed import IdIndex, KeyedSums, pair_key, split_pair_key
from i24_track.metrics.step_batch import DenseBatch, StepBatch
from i24_track.sparse_matching import max_weight_total

__all__ = ["DEFAULT_CACHE_BYTES", "StepSource", "StreamScores", "evaluate_stream"]

#: A re-iterable sequence: each call returns a fresh iterator over the same batches.
StepSource = Callable[[], Iterable[StepBatch]]

#: Contested HOTA edges kept for pass 2 up to this size (32 B each); beyond, re-read.
DEFAULT_CACHE_BYTES = 256 * 2**20

_EPS = np.finfo(float).eps
#: A lone edge above this similarity has a positive HOTA weight whatever the alignment.
_SURE = 1e-9
#: A match of similarity s passes alpha a iff s >= ALPHAS[a] - eps (as hota()); its "level"
#: is the number of alphas it passes, 0..19.
_LEVEL_EDGES = ALPHAS - _EPS
_LEVELS = len(ALPHAS) + 1
_PADDED_EDGES = np.r_[-np.inf, _LEVEL_EDGES, np.inf]
# columns of the per-pair table: potential, steps >= threshold - eps, steps >= threshold,
# then the HOTA matches per level
_POT, _ID, _EXACT, _HIST = 0, 1, 2, 3
#: Per-batch (ids x steps) and (truth x tracker ids) tables are filled directly (bincount)
#: up to _DENSE_CELLS and _DENSE_PER_ENTRY cells per entry (+ _DENSE_MIN); else sorted.
_DENSE_CELLS = 2**22
_DENSE_PER_ENTRY = 16
_DENSE_MIN = 2**16


@dataclass(frozen=True)
class StreamScores:
    """Every score of one sequence (see the module docstring)."""

    hota: HotaResult
    clear: ClearResult
    identity: IdentityResult
    recall_per_gt: float
    ids_per_gt: float
    num_timesteps: int


@dataclass(frozen=True, eq=False)
class _Contested:
    """One batch's HOTA edges left to pass 2, rows and columns renumbered (monotone)."""

    rows: np.ndarray
    cols: np.ndarray
    n_rows: int
    n_cols: int
    sims: np.ndarray
    keys: np.ndarray

    @property
    def nbytes(self) -> int:
        return self.rows.nbytes + self.cols.nbytes + self.sims.nbytes + self.keys.nbytes


def _compact(i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int,
                                                     int]:
    """Rows and columns renumbered 0.. in order (assignments are unchanged by it)."""
    ui, ci = np.unique(i, return_inverse=True)
    uj, cj = np.unique(j, return_inverse=True)
    return ci, cj, ui, len(ui), len(uj)


def _level(s: np.ndarray) -> np.ndarray:
    """(N,) level of each similarity: ``searchsorted(_LEVEL_EDGES, s, "right")``, by a guess
    from 20 s corrected against the edges (fewer operations than a binary search)."""
    guess = np.clip((s * _LEVELS).astype(np.int64), 0, _LEVELS - 1)
    guess += s >= _PADDED_EDGES[guess + 1]
    guess -= s < _PADDED_EDGES[guess]
    return guess


def _bump(counts: np.ndarray, index: np.ndarray, n: int) -> np.ndarray:
    """``counts`` grown to ``n`` entries, plus one at each ``index``."""
    out = np.zeros(max(n, len(counts)), np.int64)
    out[:len(counts)] = counts
    return out + np.bincount(index, minlength=len(out))


def _hota_edges(d: DenseBatch) -> tuple[np.ndarray, np.ndarray]:
    """Pair keys of the batch's edges, and which ones are settled (lone, similarity > _SURE)."""
    b = d.batch
    keys = pair_key(d.gt[b.rows], d.tracker[b.cols])
    lone = b.lone & (b.sims > _SURE)
    return keys, lone


def _direct(cells: int, entries: int) -> bool:
    """Whether a per-batch table of ``cells`` is filled directly (bincount) rather than by
    sorting its ``entries``."""
    return cells <= min(_DENSE_CELLS, _DENSE_PER_ENTRY * entries + _DENSE_MIN)


def _pair_index(d: DenseBatch, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct pair keys of the batch's pairs and each pair's index among them."""
    b = d.batch
    n_t = len(d.tracker_uniq)
    cells = len(d.gt_uniq) * n_t
    if not _direct(cells, len(keys)):
        return np.unique(keys, return_inverse=True)
    local = d.gt_local[b.rows] * n_t + d.tracker_local[b.cols]
    used = np.bincount(local, minlength=cells) > 0
    cell = np.flatnonzero(used)
    return pair_key(d.gt_uniq[cell // n_t], d.tracker_uniq[cell % n_t]), \
        (np.cumsum(used) - 1)[local]


def _contested(d: DenseBatch, keys: np.ndarray, lone: np.ndarray) -> _Contested:
    b = d.batch
    ci, cj, _, ni, nj = _compact(b.rows[~lone], b.cols[~lone])
    return _Contested(ci, cj, ni, nj, b.sims[~lone], keys[~lone])


class _Sequence:
    """Both passes' state for one evaluation (an instance per call)."""

    def __init__(self, threshold: float) -> None:
        self.threshold = threshold
        self.gt_index, self.tr_index = IdIndex(), IdIndex()
        self.gt_count = self.tr_count = self.hits = np.zeros(0, np.int64)
        self.pairs = KeyedSums(_HIST + _LEVELS)
        self.tp_level, self.loc_level = np.zeros(_LEVELS), np.zeros(_LEVELS)
        self.clear = ClearAccumulator(threshold)
        self.steps = self.gt_dets = self.tr_dets = 0

    def dense(self, b: StepBatch, check: bool) -> DenseBatch:
        """Dense ids of a batch; with ``check``, refuse an id twice in a step."""
        d = DenseBatch.build(b, self.gt_index.lookup(b.gt_ids),
                             self.tr_index.lookup(b.tracker_ids), len(self.gt_index),
                             len(self.tr_index))
        if check:
            k = max(b.num_steps, 1)
            for name, local, n, step in (
                    ("truth", d.gt_local, len(d.gt_uniq), d.gt_step),
                    ("tracker", d.tracker_local, len(d.tracker_uniq), b.tracker_step())):
                key = local * k + step
                if _direct(n * k, len(key)):
                    twice = np.flatnonzero(np.bincount(key, minlength=n * k) > 1)
                else:
                    key = np.sort(key)
                    twice = key[np.flatnonzero(key[1:] == key[:-1])]
                if len(twice):
                    raise FieldError(f"timestep {self.steps + int(twice[0] % k)}",
                                     f"duplicate {name} ids")
        return d

    def first_pass(self, b: StepBatch) -> _Contested:
        """Accumulate one batch; returns its contested HOTA edges."""
        d = self.dense(b, check=True)
        n_gt, n_tr = len(self.gt_index), len(self.tr_index)
        self.gt_count = _bump(self.gt_count, d.gt, n_gt)
        self.tr_count = _bump(self.tr_count, d.tracker, n_tr)
        self.clear.add(d, n_gt)
        r, c, s = b.rows, b.cols, b.sims
        keys, lone = _hota_edges(d)
        # HOTA's potential: the per-step "IoU of similarities", summed per pair
        row_sum = np.bincount(r, weights=s, minlength=len(d.gt))
        col_sum = np.bincount(c, weights=s, minlength=len(d.tracker))
        denom = row_sum[r] + col_sum[c] - s
        good = denom > _EPS
        potential = np.zeros(len(s))
        potential[good] = s[good] / denom[good]
        level = _level(s)
        self.tp_level += np.bincount(level[lone], minlength=_LEVELS)
        self.loc_level += np.bincount(level[lone], weights=s[lone], minlength=_LEVELS)
        unique, inv = _pair_index(d, keys)
        rows = np.zeros((len(unique), _HIST + _LEVELS))
        rows[:, _POT] = np.bincount(inv, weights=potential, minlength=len(unique))
        rows[:, _ID] = np.bincount(inv, weights=s >= self.threshold - _EPS,
                                   minlength=len(unique))
        rows[:, _EXACT] = np.bincount(inv, weights=s >= self.threshold, minlength=len(unique))
        rows[:, _HIST:] = np.bincount(inv[lone] * _LEVELS + level[lone],
                                      minlength=len(unique) * _LEVELS).reshape(-1, _LEVELS)
        self.pairs.add(unique, rows)
        self._recall(d)
        self.steps += b.num_steps
        self.gt_dets += len(d.gt)
        self.tr_dets += len(d.tracker)
        return _contested(d, keys, lone)

    def _recall(self, d: DenseBatch) -> None:
        """The per-step Hungarian matching at IoU >= threshold of recall per truth id."""
        b = d.batch
        ok = b.sims >= self.threshold
        r, c, s = b.rows[ok], b.cols[ok], b.sims[ok]
        lone = b.lone_among(ok)
        matched = [r[lone]]
        if not lone.all():
            ci, cj, ui, ni, nj = _compact(r[~lone], c[~lone])
            rows, _ = sparse_assignment(ci, cj, 1.0 - s[~lone], ni, nj)
            matched.append(ui[rows])
        self.hits = _bump(self.hits, d.gt[np.concatenate(matched)], len(self.gt_index))

    def reread(self, source: StepSource) -> Iterator[_Contested]:
        """Pass 2 without the kept edges: the source again, checked to be the same."""
        n_gt, n_tr = len(self.gt_index), len(self.tr_index)
        steps = gt_dets = tr_dets = 0
        for b in source():
            d = self.dense(b, check=False)
            if (len(self.gt_index), len(self.tr_index)) != (n_gt, n_tr):
                raise ValueError("the source gave other ids the second time")
            steps, gt_dets, tr_dets = steps + b.num_steps, gt_dets + len(d.gt), \
                tr_dets + len(d.tracker)
            yield _contested(d, *_hota_edges(d))
        if (steps, gt_dets, tr_dets) != (self.steps, self.gt_dets, self.tr_dets):
            raise ValueError("the source gave other steps the second time: a StepSource "
                             "must return a fresh iterator over the same batches per call")

    def second_pass(self, blocks: Iterable[_Contested]) -> None:
        """Match the contested HOTA edges with the final alignment."""
        keys, table = self.pairs.result()
        gi, ti = split_pair_key(keys)
        pot = table[:, _POT]
        align = pot / (self.gt_count[gi].astype(float) + self.tr_count[ti] - pot)
        for blk in blocks:
            if not len(blk.sims):
                continue
            weight = align[np.searchsorted(keys, blk.keys)] * blk.sims
            sel = max_weight_assignment(blk.rows, blk.cols, weight, blk.n_rows, blk.n_cols)
            s = blk.sims[sel]
            level = _level(s)
            self.tp_level += np.bincount(level, minlength=_LEVELS)
            self.loc_level += np.bincount(level, weights=s, minlength=_LEVELS)
            rows = np.zeros((len(sel), _HIST + _LEVELS))
            rows[np.arange(len(sel)), _HIST + level] = 1.0
            self.pairs.add(blk.keys[sel], rows)

    def scores(self) -> StreamScores:
        n_gt, n_tr = len(self.gt_index), len(self.tr_index)
        gt_rank, tr_rank = self.gt_index.sorted_rank(), self.tr_index.sorted_rank()
        # everything per id in the numbering of EvalSequence (ids sorted by value)
        gt_count, tr_count, hits = (np.zeros(n, np.int64) for n in (n_gt, n_tr, n_gt))
        gt_count[gt_rank], tr_count[tr_rank] = self.gt_count[:n_gt], self.tr_count[:n_tr]
        hits[gt_rank] = np.r_[self.hits, np.zeros(n_gt - len(self.hits), np.int64)][:n_gt]
        keys, table = self.pairs.result()
        gi, ti = split_pair_key(keys)
        gi, ti = gt_rank[gi], tr_rank[ti]
        order = np.argsort(pair_key(gi, ti))
        gi, ti, table = gi[order], ti[order], table[order]
        # HOTA: a match at level l passes alphas 0..l-1
        hist = table[:, _HIST:]
        passing = np.cumsum(hist[:, ::-1], axis=1)[:, ::-1][:, 1:]
        tp = np.cumsum(self.tp_level[::-1])[::-1][1:]
        loc = np.cumsum(self.loc_level[::-1])[::-1][1:]
        counts = []
        for a in range(len(ALPHAS)):
            nz = passing[:, a] > 0
            counts.append(sparse.coo_matrix((passing[nz, a], (gi[nz], ti[nz])),
                                            shape=(n_gt, n_tr)) if nz.any() else None)
        h = hota_from_counts(tp, self.gt_dets - tp, self.tr_dets - tp, loc, counts,
                             gt_count.astype(float), tr_count.astype(float))
        idc = table[:, _ID]
        nz = idc > 0
        idtp = int(max_weight_total(gi[nz], ti[nz], idc[nz], n_gt, n_tr))
        ident = IdentityResult(idtp, self.gt_dets - idtp, self.tr_dets - idtp)
        exact = table[:, _EXACT] > 0
        ids_per_gt = float(exact.sum() / len(np.unique(gi[exact]))) if exact.any() else 0.0
        recall = float(np.mean(hits / gt_count)) if n_gt else 0.0
        clear = self.clear.result(self.gt_count[:n_gt], self.gt_dets, self.tr_dets)
        return StreamScores(h, clear, ident, recall, ids_per_gt, self.steps)


def evaluate_stream(source: StepSource, threshold: float = 0.5,
                    cache_bytes: int = DEFAULT_CACHE_BYTES) -> StreamScores:
    """Every score of the sequence ``source()`` yields, CLEAR / identity / recall matched at
    ``threshold`` (HOTA over alphas 0.05..0.95).

    Args:
        source: called once, or twice when the contested HOTA edges exceed ``cache_bytes``.
    Raises:
        ValueError: an id twice in one step, or a second reading that differs.
    """
    state = _Sequence(float(threshold))
    kept: list[_Contested] | None = []
    size = 0
    for batch in source():
        blk = state.first_pass(batch)
        if kept is not None:
            kept.append(blk)
            size += blk.nbytes
            if size > cache_bytes:
                kept = None
    state.second_pass(kept if kept is not None else state.reread(source))
    return state.scores()

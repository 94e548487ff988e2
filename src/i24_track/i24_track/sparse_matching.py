"""The value of a maximum-weight bipartite matching on a large sparse graph, without the dense
matrices of :func:`~i24_track.assignment.max_weight_assignment`'s per-component solves.

Identity metrics (IDF1) need only the optimum's total: over an hour of traffic the truth x
tracker graph is one component of thousands of rows and tens of thousands of columns, whose
dense solve takes gigabytes.  Here each row gets a private dummy column, so a full matching
always exists, and scipy's sparse LAPJVsp minimizes ``big - weight`` over the real edges
(``big`` on the dummies): the rows matched to real columns are a maximum-weight matching.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import min_weight_full_bipartite_matching

__all__ = ["max_weight_matching", "max_weight_total"]

#: Added to the heaviest edge to make every cost positive (LAPJVsp ignores zero entries).
_MARGIN = 1.0


def max_weight_total(i: np.ndarray, j: np.ndarray, weight: np.ndarray, n_rows: int,
                     n_cols: int) -> float:
    """Total weight of a matching of rows to columns over the edges ``(i[k], j[k])`` (distinct
    pairs) that maximizes it, edges of weight <= 0 left out: the sum
    ``max_weight_assignment`` attains (unique, whatever the ties).

    Args:
        i, j: (E,) int row and column of each edge, in [0, n_rows) and [0, n_cols).
        weight: (E,) float; integer-valued weights (counts) give an exact total.
    """
    matched = max_weight_matching(i, j, weight, n_cols)
    return float(np.asarray(weight, np.float64)[matched].sum())


def max_weight_matching(i: np.ndarray, j: np.ndarray, weight: np.ndarray, n_cols: int
                        ) -> np.ndarray:
    """The edges of a maximum-weight matching (``i``, ``j``, ``weight`` as
    :func:`max_weight_total`'s; edges of weight <= 0 never matched): (M,) int64 indices
    into them."""
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    w = np.asarray(weight, np.float64)
    keep = w > 0
    edge = np.flatnonzero(keep)
    i, j, w = i[keep], j[keep], w[keep]
    if not len(i):
        return edge
    rows, inv_r = np.unique(i, return_inverse=True)      # only rows with an edge
    big = float(w.max()) + _MARGIN
    n = len(rows)
    graph = sparse.csr_matrix(
        (np.r_[big - w, np.full(n, big)],
         (np.r_[inv_r, np.arange(n)], np.r_[j, n_cols + np.arange(n)])),
        shape=(n, n_cols + n))
    _, col = min_weight_full_bipartite_matching(graph)
    real = np.flatnonzero(col < n_cols)
    key = inv_r * n_cols + j
    order = np.argsort(key)
    return edge[order[np.searchsorted(key[order], real * n_cols + col[real])]]

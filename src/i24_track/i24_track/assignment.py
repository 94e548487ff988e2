"""Assignment on gated (sparse) cost: Hungarian or greedy, solved per connected component.

Gating leaves each track a handful of candidate boxes, so the bipartite graph splits into
many small components.  One-to-one components (the vast majority) are assigned at once with
array operations; only the rest go to ``linear_sum_assignment`` (or the greedy rule) one
component at a time.  This keeps a 1,000-track step far below a dense 1,000 x 1,000 solve.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.optimize import linear_sum_assignment
from scipy.sparse.csgraph import connected_components

__all__ = ["greedy_assignment", "sparse_assignment"]


def greedy_assignment(i: np.ndarray, j: np.ndarray, cost: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Greedy matching (cheapest pair first), by rounds of mutual best choices.

    With distinct costs this equals the sequential greedy rule: the cheapest remaining pair
    is always mutually best, and taking mutual-best pairs never blocks a cheaper one.
    """
    i, j, cost = i.copy(), j.copy(), cost.astype(np.float64).copy()
    rows, cols = [], []
    while len(i):
        order = np.lexsort((j, i, cost))
        i, j, cost = i[order], j[order], cost[order]
        best_for_row = np.unique(i, return_index=True)[1]
        best_for_col = np.unique(j, return_index=True)[1]
        mutual = np.intersect1d(best_for_row, best_for_col)
        r, c = i[mutual], j[mutual]
        rows.append(r)
        cols.append(c)
        keep = ~np.isin(i, r) & ~np.isin(j, c)
        i, j, cost = i[keep], j[keep], cost[keep]
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(rows), np.concatenate(cols)


def sparse_assignment(i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int,
                      n_cols: int, solver: str = "hungarian") -> tuple[np.ndarray, np.ndarray]:
    """Match rows to columns over the allowed pairs ``(i[k], j[k])`` of ``cost[k]``.

    Args:
        solver: ``"hungarian"`` (minimum total cost with the most pairs) or ``"greedy"``.
    Returns:
        matched (rows, cols), each (K,) int64.
    """
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    cost = np.asarray(cost, np.float64)
    if len(i) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if solver == "greedy":
        return greedy_assignment(i, j, cost)
    if solver != "hungarian":
        raise ValueError(f"solver must be 'hungarian' or 'greedy', got {solver!r}")
    graph = sparse.coo_matrix((np.ones(len(i)), (i, n_rows + j)),
                              shape=(n_rows + n_cols, n_rows + n_cols))
    _, label = connected_components(graph, directed=False)
    comp = label[i]
    edges = np.bincount(comp, minlength=label.max() + 1)
    n_r = np.bincount(label[:n_rows], minlength=label.max() + 1)
    n_c = np.bincount(label[n_rows:], minlength=label.max() + 1)
    single = (edges == 1) & (n_r == 1) & (n_c == 1)
    one = single[comp]
    rows, cols = [i[one]], [j[one]]
    rest = np.flatnonzero(~one)
    if len(rest):
        order = rest[np.argsort(comp[rest], kind="stable")]
        bounds = np.flatnonzero(np.diff(comp[order])) + 1
        for block in np.split(order, bounds):
            ri, ci = np.unique(i[block], return_inverse=True)
            cj, cjn = np.unique(j[block], return_inverse=True)
            big = cost[block].max() * 10 + 1e6
            dense = np.full((len(ri), len(cj)), big)
            dense[ci, cjn] = cost[block]
            r, c = linear_sum_assignment(dense)
            ok = dense[r, c] < big
            rows.append(ri[r[ok]])
            cols.append(cj[c[ok]])
    return np.concatenate(rows), np.concatenate(cols)

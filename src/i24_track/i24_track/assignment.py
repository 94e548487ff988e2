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


def max_weight_assignment(i: np.ndarray, j: np.ndarray, weight: np.ndarray, n_rows: int,
                          n_cols: int) -> np.ndarray:
    """Indices of the pairs (into ``i, j, weight``) of the matching that maximizes the total
    ``weight`` (> 0), any other pair being allowed at weight 0: what
    ``linear_sum_assignment(-dense)`` keeps of the dense matrix's positive pairs (up to ties),
    solved per connected component."""
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    w = np.asarray(weight, np.float64)
    edge = np.flatnonzero(w > 0)
    if len(edge) == 0:
        return np.zeros(0, np.int64)
    ie, je = i[edge], j[edge]
    # Fast path: an edge whose row and column have no other edge is its own component.
    lone = (np.bincount(ie, minlength=n_rows)[ie] == 1) & (np.bincount(je, minlength=n_cols)[je]
                                                           == 1)
    chosen = [edge[lone]]
    if lone.all():
        return chosen[0]
    edge, ie, je = edge[~lone], ie[~lone], je[~lone]
    graph = sparse.coo_matrix((np.ones(len(edge)), (ie, n_rows + je)),
                              shape=(n_rows + n_cols, n_rows + n_cols))
    n_comp, label = connected_components(graph, directed=False)
    comp = label[ie]
    rows_in = np.bincount(label[np.unique(ie)], minlength=n_comp)
    cols_in = np.bincount(label[n_rows + np.unique(je)], minlength=n_comp)
    star = ((rows_in == 1) | (cols_in == 1))[comp]
    chosen.append(_best_edge_per_component(edge[star], comp[star], w[edge[star]]))
    square = ((rows_in == 2) & (cols_in == 2))[comp]
    chosen.append(_two_by_two(edge[square], ie[square], je[square], comp[square],
                              w[edge[square]]))
    rest = np.flatnonzero(~star & ~square)
    if len(rest):
        order = rest[np.argsort(comp[rest], kind="stable")]
        for block in np.split(order, np.flatnonzero(np.diff(comp[order])) + 1):
            ri, ci = np.unique(ie[block], return_inverse=True)
            cj, cjn = np.unique(je[block], return_inverse=True)
            dense = np.zeros((len(ri), len(cj)))
            index = np.full((len(ri), len(cj)), -1)
            dense[ci, cjn] = w[edge[block]]
            index[ci, cjn] = edge[block]
            r, c = linear_sum_assignment(-dense)
            ok = dense[r, c] > 0
            chosen.append(index[r[ok], c[ok]])
    return np.concatenate(chosen)


def _best_edge_per_component(edge: np.ndarray, comp: np.ndarray, w: np.ndarray) -> np.ndarray:
    """One row (or one column) with several edges: the heaviest edge wins."""
    if len(edge) == 0:
        return edge
    order = np.lexsort((-w, comp))
    first = np.concatenate([[True], np.diff(comp[order]) != 0])
    return edge[order[first]]


def _two_by_two(edge: np.ndarray, ie: np.ndarray, je: np.ndarray, comp: np.ndarray,
                w: np.ndarray) -> np.ndarray:
    """Components of two rows and two columns: the better of the two perfect matchings
    (a missing edge weighs 0), vectorized."""
    if len(edge) == 0:
        return edge
    uc, k = np.unique(comp, return_inverse=True)
    r_lo = np.full(len(uc), np.iinfo(np.int64).max)
    c_lo = np.full(len(uc), np.iinfo(np.int64).max)
    np.minimum.at(r_lo, k, ie)
    np.minimum.at(c_lo, k, je)
    a, b = (ie != r_lo[k]).astype(int), (je != c_lo[k]).astype(int)
    weights = np.zeros((len(uc), 2, 2))
    weights[k, a, b] = w
    diagonal = weights[:, 0, 0] + weights[:, 1, 1] >= weights[:, 0, 1] + weights[:, 1, 0]
    return edge[diagonal[k] == (a == b)]

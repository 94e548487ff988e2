"""Assignment on gated (sparse) cost: Hungarian or greedy, solved per connected component.

Gating leaves each track a handful of candidate boxes, so the bipartite graph splits into
many small components.  One-to-one components (the vast majority) are assigned at once with
array operations, and so are stars (one row or one column: its cheapest edge, the first of
equal ones, as ``linear_sum_assignment`` picks); only the rest go to
``linear_sum_assignment`` (or the greedy rule) one component at a time.  This keeps a
1,000-track step far below a dense 1,000 x 1,000 solve.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.optimize import linear_sum_assignment
from scipy.sparse.csgraph import connected_components

from i24_msgs_py.errors import ConfigError

__all__ = ["NEAR_TIE", "PROPAGATION_ROUNDS", "greedy_assignment", "sparse_assignment"]

_EMPTY = np.zeros(0, np.int64)
#: Rounds of label propagation before the components are left to scipy's labelling.
PROPAGATION_ROUNDS = 16
#: Relative gap under which two matchings of a 2 x 2 component count as tied (solver's).
NEAR_TIE = 1e-9


def _lone(i: np.ndarray, j: np.ndarray, n_rows: int, n_cols: int
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lone mask, row degrees, column degrees): an edge whose row and column have no
    other edge is its own component."""
    deg_r = np.bincount(i, minlength=n_rows)
    deg_c = np.bincount(j, minlength=n_cols)
    return (deg_r[i] == 1) & (deg_c[j] == 1), deg_r, deg_c


def _greedy_rounds(i: np.ndarray, j: np.ndarray, cost: np.ndarray
                   ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The greedy rule's rounds of mutual best choices: (rows, cols, costs) per round, each
    in (cost, row, col) order."""
    out = []
    while len(i):
        order = np.lexsort((j, i, cost))
        i, j, cost = i[order], j[order], cost[order]
        best_for_row = np.unique(i, return_index=True)[1]
        best_for_col = np.unique(j, return_index=True)[1]
        mutual = np.intersect1d(best_for_row, best_for_col)
        r, c = i[mutual], j[mutual]
        out.append((r, c, cost[mutual]))
        keep = ~np.isin(i, r) & ~np.isin(j, c)
        i, j, cost = i[keep], j[keep], cost[keep]
    return out


def greedy_assignment(i: np.ndarray, j: np.ndarray, cost: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Greedy matching (cheapest pair first), by rounds of mutual best choices.

    With distinct costs this equals the sequential greedy rule: the cheapest remaining pair
    is always mutually best, and taking mutual-best pairs never blocks a cheaper one.  Lone
    edges (their own component) are mutual best at once; the rest go round by round.
    Returns the pairs round by round, each round in (cost, row, col) order.
    """
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    cost = np.asarray(cost, np.float64)
    if len(i) == 0:
        return _EMPTY.copy(), _EMPTY.copy()
    lone, _, _ = _lone(i, j, int(i.max()) + 1, int(j.max()) + 1)
    rounds = _greedy_rounds(i[~lone], j[~lone], cost[~lone])
    first = [(i[lone], j[lone], cost[lone])] + rounds[:1]
    r, c, w = (np.concatenate(v) for v in zip(*first, strict=True))
    order = np.lexsort((c, r, w))
    rows = [r[order]] + [x[0] for x in rounds[1:]]
    cols = [c[order]] + [x[1] for x in rounds[1:]]
    return np.concatenate(rows), np.concatenate(cols)


def _star_choices(owner: np.ndarray, other: np.ndarray, cost: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Per ``owner`` value (a star's centre): the index (into the arrays) of its cheapest
    edge (the lowest ``other`` among equal costs) and the star's lowest ``other``."""
    if len(owner) == 0:
        return _EMPTY, _EMPTY
    order = np.lexsort((other, cost, owner))
    first = np.r_[True, owner[order][1:] != owner[order][:-1]]
    return order[first], np.minimum.reduceat(other[order], np.flatnonzero(first))


def _component_keys(i: np.ndarray, j: np.ndarray, n_rows: int, n_cols: int) -> np.ndarray:
    """(E,) the lowest row of each edge's connected component: rows and columns take the
    lowest label among their neighbours until nothing changes (a few rounds for the small
    components gating leaves; past :data:`PROPAGATION_ROUNDS`, scipy's labelling)."""
    row_key = np.arange(n_rows)
    for _ in range(PROPAGATION_ROUNDS):
        col_key = np.full(n_cols, n_rows)
        np.minimum.at(col_key, j, row_key[i])
        new = row_key.copy()
        np.minimum.at(new, i, col_key[j])
        if np.array_equal(new[i], row_key[i]):
            return row_key[i]
        row_key = new
    graph = sparse.coo_matrix((np.ones(len(i)), (i, n_rows + j)),
                              shape=(n_rows + n_cols, n_rows + n_cols))
    _, label = connected_components(graph, directed=False)
    lowest = np.full(label.max() + 1, n_rows)
    np.minimum.at(lowest, label[i], i)
    return lowest[label[i]]


def _squares(i: np.ndarray, j: np.ndarray, cost: np.ndarray, key: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Components (edges sorted by ``key``, costs >= 0) of two rows, two columns and three
    or four distinct edges, at once: the cheaper perfect matching, as
    ``linear_sum_assignment`` picks it (a missing edge costs more than any pair).
    Returns (rows, cols, keys) of their pairs and the (E,) mask of the edges solved; near
    ties are left to the solver."""
    first = np.r_[True, key[1:] != key[:-1]]
    starts = np.flatnonzero(first)
    comp = np.cumsum(first) - 1
    n = len(starts)
    sizes = np.diff(np.r_[starts, len(key)])
    r_lo, r_hi = key[starts], np.maximum.reduceat(i, starts)
    c_lo, c_hi = np.minimum.reduceat(j, starts), np.maximum.reduceat(j, starts)
    a, b = i != r_lo[comp], j != c_lo[comp]
    strays = np.bincount(comp, (a & (i != r_hi[comp])) | (b & (j != c_hi[comp])), n)
    slot = comp * 4 + a * 2 + b
    repeated = np.bincount(slot, minlength=4 * n).reshape(n, 4).max(axis=1) > 1
    dense = np.full((n, 2, 2), np.inf)
    dense[comp, a.astype(np.int64), b.astype(np.int64)] = cost
    diagonal = dense[:, 0, 0] + dense[:, 1, 1]
    anti = dense[:, 0, 1] + dense[:, 1, 0]
    with np.errstate(invalid="ignore"):      # inf: a missing edge, never a tie
        near_tie = np.abs(diagonal - anti) <= NEAR_TIE * (np.abs(diagonal) + np.abs(anti))
    near_tie &= np.isfinite(diagonal) & np.isfinite(anti)
    two = ((sizes == 3) | (sizes == 4)) & (strays == 0) & ~repeated & ~near_tie
    d, x = two & (diagonal < anti), two & ~(diagonal < anti)
    rows = np.concatenate([r_lo[d], r_hi[d], r_lo[x], r_hi[x]])
    cols = np.concatenate([c_lo[d], c_hi[d], c_hi[x], c_lo[x]])
    keys = np.concatenate([r_lo[d], r_lo[d], r_lo[x], r_lo[x]])
    return rows, cols, keys, two[comp]


def _general(i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int, n_cols: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``linear_sum_assignment`` per connected component (missing pairs cost ``big``):
    (rows, cols, the component's lowest row) of the matched pairs; the components of two
    rows and two columns (most of this rest) at once when no cost is negative."""
    key = _component_keys(i, j, n_rows, n_cols)
    order = np.argsort(key, kind="stable")
    i, j, cost, key = i[order], j[order], cost[order], key[order]
    rows, cols, keys = [_EMPTY], [_EMPTY], [_EMPTY]
    rest = np.arange(len(i))
    if cost.min() >= 0:
        r, c, k, solved = _squares(i, j, cost, key)
        rows.append(r)
        cols.append(c)
        keys.append(k)
        rest = rest[~solved]
    if len(rest) == 0:
        return rows[1], cols[1], keys[1]
    for block in np.split(rest, np.flatnonzero(np.diff(key[rest])) + 1):
        ri, ci = np.unique(i[block], return_inverse=True)
        cj, cjn = np.unique(j[block], return_inverse=True)
        big = cost[block].max() * 10 + 1e6
        dense = np.full((len(ri), len(cj)), big)
        dense[ci, cjn] = cost[block]
        r, c = linear_sum_assignment(dense)
        ok = dense[r, c] < big
        rows.append(ri[r[ok]])
        cols.append(cj[c[ok]])
        keys.append(np.full(int(ok.sum()), ri[0]))
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(keys)


def sparse_assignment(i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int,
                      n_cols: int, solver: str = "hungarian") -> tuple[np.ndarray, np.ndarray]:
    """Match rows to columns over the allowed pairs ``(i[k], j[k])`` of ``cost[k]``.

    Args:
        solver: ``"hungarian"`` (minimum total cost with the most pairs) or ``"greedy"``.
    Returns:
        matched (rows, cols), each (K,) int64: the one-to-one components' pairs in input
        order, then the other components' by their lowest row, each by row.
    """
    i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
    cost = np.asarray(cost, np.float64)
    if len(i) == 0:
        return _EMPTY.copy(), _EMPTY.copy()
    if solver == "greedy":
        return greedy_assignment(i, j, cost)
    if solver != "hungarian":
        raise ConfigError(f"solver must be 'hungarian' or 'greedy', got {solver!r}")
    lone, deg_r, deg_c = _lone(i, j, n_rows, n_cols)
    if lone.all():
        return i.copy(), j.copy()
    if not np.isfinite(cost).all():          # as linear_sum_assignment treats them
        r, c, key = _general(i[~lone], j[~lone], cost[~lone], n_rows, n_cols)
    else:
        rest = np.flatnonzero(~lone)
        ir, jr, cr = i[rest], j[rest], cost[rest]
        # stars: a row all of whose columns are its alone (or a column, of rows)
        row_ok = np.ones(n_rows, bool)
        row_ok[ir[deg_c[jr] != 1]] = False
        col_ok = np.ones(n_cols, bool)
        col_ok[jr[deg_r[ir] != 1]] = False
        row_star, col_star = row_ok[ir], col_ok[jr]
        pick_r, _ = _star_choices(ir[row_star], jr[row_star], cr[row_star])
        pick_c, key_c = _star_choices(jr[col_star], ir[col_star], cr[col_star])
        other = ~row_star & ~col_star
        r_g, c_g, key_g = (_general(ir[other], jr[other], cr[other], n_rows, n_cols)
                           if other.any() else (_EMPTY, _EMPTY, _EMPTY))
        r = np.concatenate([ir[row_star][pick_r], ir[col_star][pick_c], r_g])
        c = np.concatenate([jr[row_star][pick_r], jr[col_star][pick_c], c_g])
        key = np.concatenate([ir[row_star][pick_r], key_c, key_g])
    order = np.lexsort((r, key))
    return np.concatenate([i[lone], r[order]]), np.concatenate([j[lone], c[order]])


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

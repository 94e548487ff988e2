"""The trackers' fast paths against the definitions they replace, on seeded inputs.

Each fast path must give what its plain definition gives, to the bit where the tracker's
output depends on it: the Kalman closed forms against the matrix products, the sweeps
against the gated all-pairs IoU, the per-component assignment against one
``linear_sum_assignment`` per connected component, the NMS rounds against the sequential
greedy rule.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from scipy import sparse
from scipy.optimize import linear_sum_assignment
from scipy.sparse.csgraph import connected_components

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray
from i24_track.assignment import greedy_assignment, sparse_assignment
from i24_track.iou import intervals, overlap_iou, pairwise_iou_sparse
from i24_track.kalman import KalmanBank, KalmanParams, fused_multiply_add
from i24_track.nms import nms
from i24_track.step import Step


def test_fused_multiply_add_rounds_once() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=4000) * 2.0 ** rng.integers(-30, 30, 4000)
    b = rng.normal(size=4000) * 2.0 ** rng.integers(-30, 30, 4000)
    c = np.concatenate([rng.normal(size=2000) * 1e3, -(a * b)[2000:]])   # with cancellation
    exact = [float(Fraction(x) * Fraction(y) + Fraction(z))
             for x, y, z in zip(a.tolist(), b.tolist(), c.tolist(), strict=True)]
    np.testing.assert_array_equal(fused_multiply_add(a, b, c), exact)


def _matrix_predict(x: np.ndarray, p: np.ndarray, dt: np.ndarray, q: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """x = F x, P = F P F^T + Q dt / 0.1 with F = I + dt e_x e_v^T, each multiply-add fused
    (the definition the closed form rounds like)."""
    x, p = x.copy(), p.copy()
    x[:, 0] = x[:, 0] + dt * x[:, 5]
    fp_xx = fused_multiply_add(dt, p[:, 5, 0], p[:, 0, 0])
    fp_xv = fused_multiply_add(dt, p[:, 5, 5], p[:, 0, 5])
    p_vx = fused_multiply_add(p[:, 5, 5], dt, p[:, 5, 0])
    p[:, 0, 0] = fused_multiply_add(fp_xv, dt, fp_xx)
    p[:, 0, 5], p[:, 5, 0] = fp_xv, p_vx
    idx = np.arange(6)
    p[:, idx, idx] += q * (dt / 0.1)[:, None]
    return x, p


def test_kalman_closed_forms_against_the_matrix_form() -> None:
    rng = np.random.default_rng(1)
    params = KalmanParams()
    bank = KalmanBank(params)
    meas = rng.normal(0, 40, (50, 5)) + [1000, 20, 15, 6, 5]
    bank.spawn(meas, rng.normal(88, 10, 50), rng.integers(0, 6, 50))
    dt = rng.uniform(0, 0.3, 50)
    x_ref, p_ref = _matrix_predict(bank.x, bank.p, dt, np.asarray(params.q))
    bank.predict(dt)
    np.testing.assert_array_equal(bank.x, x_ref)
    np.testing.assert_array_equal(bank.p, p_ref)
    # update: K = P H^T (H P H^T + R)^-1, x += K (z - H x), P -= K H P, on a subset
    idx = rng.choice(50, 30, replace=False)
    z = bank.x[idx, :5] + rng.normal(0, 3, (30, 5))
    p = bank.p[idx]
    s = p[:, :5, :5] + np.diag(params.r)
    k = p[:, :, :5] @ np.linalg.inv(s)
    x_ref = bank.x[idx] + np.einsum("nij,nj->ni", k, z - bank.x[idx, :5])
    p_ref = p - k @ p[:, :5, :]
    bank.update(idx, z)
    np.testing.assert_array_equal(bank.x[idx], x_ref)
    np.testing.assert_array_equal(bank.p[idx], p_ref)
    assert bank.p[0, 0, 5] > 0 and bank.p[0, 1, 5] == 0       # only x and v are coupled


def _footprints(rng: np.random.Generator, n: int) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    x = np.round(rng.uniform(0, 300, n))
    length = rng.choice([0.0, 5.0, 15.0, 70.0], n)
    direction = rng.choice([1, -1], n)
    iv = intervals(x, np.round(rng.uniform(-20, 20, n)), length, rng.choice([0.0, 6.0], n),
                   direction)
    return iv, direction


def test_overlap_sweeps_find_the_gated_pairs() -> None:
    rng = np.random.default_rng(2)
    for _ in range(200):
        (a, da), (b, db) = _footprints(rng, rng.integers(0, 80)), _footprints(rng, 60)
        i, j, iou = pairwise_iou_sparse(a, b)
        want = set(zip(i.tolist(), j.tolist(), iou.tolist(), strict=True))
        got = overlap_iou(a, b)
        assert set(zip(*(v.tolist() for v in got), strict=True)) == want
        got = overlap_iou(a, b, da, db)                         # one direction only
        assert set(zip(*(v.tolist() for v in got), strict=True)) == {
            w for w in want if da[w[0]] == db[w[1]]}
        i, j, iou = pairwise_iou_sparse(a, a)
        mine = overlap_iou(a)                                   # each pair of distinct boxes once
        assert len(mine[0]) * 2 == (i != j).sum()
        both = {(p, q, v) for p, q, v in zip(*(w.tolist() for w in mine), strict=True)}
        both |= {(q, p, v) for p, q, v in both}
        assert both == {(p, q, v) for p, q, v in zip(i.tolist(), j.tolist(), iou.tolist(),
                                                     strict=True) if p != q}


def _reference_assignment(i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int,
                          n_cols: int) -> tuple[np.ndarray, np.ndarray]:
    """One linear_sum_assignment per connected component (missing pairs cost ``big``): the
    single-edge components first in input order, then the others by their lowest row."""
    graph = sparse.coo_matrix((np.ones(len(i)), (i, n_rows + j)),
                              shape=(n_rows + n_cols, n_rows + n_cols))
    _, label = connected_components(graph, directed=False)
    comp = label[i]
    edges = np.bincount(comp)
    single = (edges == 1)[comp] & (np.bincount(i, minlength=n_rows)[i] == 1) \
        & (np.bincount(j, minlength=n_cols)[j] == 1)
    rows, cols = [i[single]], [j[single]]
    for c in np.unique(comp[~single]):
        block = np.flatnonzero((comp == c) & ~single)
        ri, ci = np.unique(i[block], return_inverse=True)
        cj, cjn = np.unique(j[block], return_inverse=True)
        big = cost[block].max() * 10 + 1e6
        dense = np.full((len(ri), len(cj)), big)
        dense[ci, cjn] = cost[block]
        r, cc = linear_sum_assignment(dense)
        ok = dense[r, cc] < big
        rows.append(ri[r[ok]])
        cols.append(cj[cc[ok]])
    return np.concatenate(rows), np.concatenate(cols)


@pytest.mark.parametrize("ties", [False, True])
def test_sparse_assignment_per_component(ties: bool) -> None:
    rng = np.random.default_rng(3 + ties)
    for _ in range(1500):
        n_rows, n_cols = rng.integers(1, 12, 2)
        pairs = np.unique(rng.integers(0, n_rows, 3 * n_rows) * 100
                          + rng.integers(0, n_cols, 3 * n_rows))
        rng.shuffle(pairs)
        i, j = pairs // 100, pairs % 100
        cost = (rng.choice([0.5, 1.0, 2.0], len(i)) if ties else rng.uniform(0, 10, len(i)))
        rows, cols = sparse_assignment(i, j, cost, n_rows, n_cols)
        want = _reference_assignment(i, j, cost, n_rows, n_cols)
        np.testing.assert_array_equal(rows, want[0])            # the same pairs, same order
        np.testing.assert_array_equal(cols, want[1])


def test_greedy_assignment_takes_the_cheapest_first() -> None:
    rng = np.random.default_rng(5)
    for _ in range(500):
        n = rng.integers(1, 30)
        i, j = rng.integers(0, 8, n), rng.integers(0, 8, n)
        keep = np.unique(i * 8 + j, return_index=True)[1]
        i, j, cost = i[keep], j[keep], rng.uniform(0, 1, len(keep))
        taken, rows, cols = set(), set(), set()
        for k in np.argsort(cost):                               # the sequential rule
            if i[k] not in rows and j[k] not in cols:
                taken.add((int(i[k]), int(j[k])))
                rows.add(i[k])
                cols.add(j[k])
        r, c = greedy_assignment(i, j, cost)
        assert set(zip(r.tolist(), c.tolist(), strict=True)) == taken


def test_nms_is_the_sequential_greedy_rule() -> None:
    rng = np.random.default_rng(6)
    for _ in range(300):
        n = rng.integers(0, 60)
        x, y = np.round(rng.uniform(0, 100, n)), np.round(rng.uniform(-10, 10, n))
        length, width = rng.choice([5.0, 15.0, 40.0], n), np.full(n, 6.0)
        direction, score = rng.choice([1, -1], n), np.round(rng.uniform(0, 1, n), 1)
        iv = intervals(x, y, length, width, direction)
        i, j, iou = pairwise_iou_sparse(iv, iv)
        over = {(a, b) for a, b, v in zip(i.tolist(), j.tolist(), iou.tolist(), strict=True)
                if v > 0.1 and a != b}
        kept: list[int] = []
        for k in np.argsort(-score, kind="stable").tolist():
            if not any((k, m) in over for m in kept):
                kept.append(k)
        assert nms(x, y, length, width, direction, score, 0.1).tolist() == sorted(kept)


def test_trusted_selections_are_frozen_copies() -> None:
    boxes = RoadwayBoxesArray(stamp_ns=5, x=[1.0, 2.0, 3.0], y=[0.5, 1.5, 2.5],
                              length=[15.0] * 3, width=[6.0] * 3, height=[5.0] * 3,
                              direction=[1, -1, 1], classes=[0, 1, 2], confidences=[0.9] * 3,
                              camera_ids=np.array(["A", "B", "C"], dtype=object))
    step = Step(boxes, np.array([3, 4, 5]))
    part = step.select(np.array([True, False, True]))
    assert part.boxes == boxes.select(np.array([0, 2]))         # what the validated path gives
    assert part.box_stamps_ns.tolist() == [3, 5] and part.stamp_ns == 5
    assert not part.boxes.x.flags.writeable and not part.box_stamps_ns.flags.writeable
    assert boxes.x.tolist() == [1.0, 2.0, 3.0]
    tracks = TracksArray.trusted(**{f: getattr(TracksArray(stamp_ns=1), f)
                                    for f in TracksArray.__dataclass_fields__})
    assert len(tracks) == 0 and tracks == TracksArray(stamp_ns=1)

"""The hour-scale evaluation's fast paths equal their definitions on seeded data: the scored
pairs found while reading (vs the range read first), medians read at the middles of the
sort (vs the whole sort), the identity total from the sparse solver (vs the per-component
one), the frame check by reductions (vs per state)."""

from __future__ import annotations

import numpy as np
import pytest

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.assignment import max_weight_assignment
from i24_track.eval_inputs import _all_good, _bad_rows
from i24_track.eval_stream import frame_pairs
from i24_track.metrics.sizes import group_ids, group_medians, sorted_within
from i24_track.protocol import scored_range
from i24_track.scored_pairs import ScoredPairs, first_state_stamp
from i24_track.sparse_matching import max_weight_total

_NS = 100_000_000


def _frame(stamp: int, n: int, rng: np.random.Generator) -> TracksArray:
    f32 = lambda: rng.uniform(1, 20, n).astype(np.float32)   # noqa: E731
    return TracksArray(stamp_ns=stamp, ids=rng.permutation(50)[:n].astype(np.uint64),
                       x=rng.uniform(0, 100, n), y=f32(), length=f32(), width=f32(),
                       height=f32(), speed=f32(), direction=np.ones(n, np.int8),
                       classes=np.zeros(n, np.uint8), confidences=np.ones(n, np.float32),
                       status=np.zeros(n, np.uint8))


def _frames(counts: list[int], seed: int, every: int = 1) -> list[TracksArray]:
    rng = np.random.default_rng(seed)
    return [_frame(k * _NS, n, rng) for k, n in enumerate(counts) if k % every == 0]


@pytest.mark.parametrize("seed", range(6))
def test_scored_pairs_equal_pairs_over_the_range_read_first(seed):
    rng = np.random.default_rng(seed)
    counts = [int(c) if rng.random() > 0.3 else 0 for c in rng.integers(0, 6, 40)]
    counts[:3], counts[-4:] = [0, 0, 0], [0, 3, 0, 0]       # empty edges, a lone late state
    truth, tracks = _frames(counts, seed), _frames([4] * 40, seed + 100, every=2)
    det = (int(rng.integers(0, 10)) * _NS, int(rng.integers(25, 45)) * _NS)
    pairs = ScoredPairs(lambda: iter(truth), lambda: iter(tracks), det)
    got = list(pairs())
    stamps = [f.stamp_ns for f in truth if len(f)]
    span = scored_range((min(stamps), max(stamps)), det)
    want = list(frame_pairs(lambda: iter(truth), lambda: iter(tracks), span)())
    assert pairs.span == span
    assert [(g.stamp_ns, t is None) for g, t in got] == \
        [(g.stamp_ns, t is None) for g, t in want]
    assert all(a[0] is b[0] and a[1] is b[1] for a, b in zip(got, want, strict=True))


def test_scored_pairs_raise_the_errors_of_the_range():
    empty = _frames([0] * 5, 0)
    with pytest.raises(I24Error, match="no truth here"):
        list(ScoredPairs(lambda: iter(empty), lambda: iter(empty), (0, 10 * _NS),
                         "no truth here")())
    late = _frames([0] * 5 + [2] * 5, 1)
    with pytest.raises(I24Error, match="do not overlap"):
        list(ScoredPairs(lambda: iter(late), lambda: iter(late), (0, 2 * _NS))())


@pytest.mark.parametrize("seed", range(4))
def test_group_medians_equal_the_middles_of_the_sorted_groups(seed):
    rng = np.random.default_rng(seed)
    ids = rng.integers(0, 300, 5000)
    values = rng.choice(np.float32([1.5, 2.25, 7.0, 11.0, 3.0]), 5000) * \
        rng.uniform(0.5, 2, 5000).astype(np.float32)
    if seed % 2:    # -0.0, 0.0, NaN: the lexsort path
        values[rng.integers(0, 5000, 40)] = rng.choice(np.float32([0.0, -0.0, np.nan]), 40)
    _, group = group_ids(ids)
    counts = np.bincount(group)
    starts = np.cumsum(counts) - counts
    ordered = sorted_within(values, group)
    want = 0.5 * (ordered[starts + (counts - 1) // 2] + ordered[starts + counts // 2])
    np.testing.assert_array_equal(group_medians(values, group, counts), want)


@pytest.mark.parametrize("seed", range(20))
def test_sparse_identity_total_equals_the_assignment(seed):
    rng = np.random.default_rng(seed)
    n_rows, n_cols = int(rng.integers(1, 40)), int(rng.integers(1, 60))
    cells = rng.choice(n_rows * n_cols, size=int(rng.integers(0, n_rows * n_cols // 2 + 2)),
                       replace=False)
    i, j = cells // n_cols, cells % n_cols
    w = rng.integers(-2, 30, len(i)).astype(float)     # <= 0: not an edge
    k = max_weight_assignment(i, j, w, n_rows, n_cols)
    assert max_weight_total(i, j, w, n_rows, n_cols) == w[k].sum()


def test_frame_check_by_reductions_agrees_with_the_per_state_one():
    rng = np.random.default_rng(3)
    for name, value in [(None, 0.0), ("x", np.inf), ("y", np.nan), ("speed", -np.inf),
                        ("length", -1.0), ("height", -0.0), ("width", np.float32(3e38))]:
        frame = _frame(0, 6, rng)
        if name is not None:
            column = np.array(getattr(frame, name))
            column[2] = value
            frame = TracksArray(**{**frame.__dict__, name: column})
        nonfinite, negative = _bad_rows(frame)
        assert _all_good(frame) == (not nonfinite.any() and not negative.any())


def test_first_state_stamp_reads_no_further_than_it():
    frames = _frames([0, 0, 3, 2], 5)
    read = []

    def it():
        for f in frames:
            read.append(f.stamp_ns)
            yield f

    assert first_state_stamp(it()) == 2 * _NS
    assert read == [0, _NS, 2 * _NS]
    assert first_state_stamp(iter(_frames([0, 0], 6))) is None

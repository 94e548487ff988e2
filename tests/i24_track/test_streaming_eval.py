"""The streaming evaluator (:mod:`i24_track.metrics.streaming`) against the in-memory one:
the same scores (to 1e-9) on seeded synthetic sequences (identity switches, misses, false
positives, empty steps, tracker dropouts, contested matches), on roadway frames and on the
default scenario; the published MOTChallenge values; its building blocks."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from i24_msgs_py.arrays import TracksArray
from i24_track.assignment import sparse_assignment
from i24_track.batch import run_tracker
from i24_track.evaluate import (
    TrackScores,
    evaluate_tracks,
    median_size_table,
    median_sizes,
    paired_frames,
    roadway_sequence,
    score_tracks,
    stream_evaluation,
    stream_scores,
    stream_trajectory_errors,
    trajectory_errors,
)
from i24_track.iou import intervals, pairwise_iou_sparse
from i24_track.metrics import (
    EvalSequence,
    StepBatch,
    clear_mot,
    evaluate_stream,
    hota,
    identity,
    sequence_batches,
)
from i24_track.metrics.keyed import IdIndex, KeyedSums
from i24_track.metrics.mot_files import mot_sequence
from i24_track.metrics.roadway import batch_iou, flat_frames, footprints
from i24_track.metrics.streaming import StreamScores
from i24_track.scoring import score_frames
from i24_track.trackers import make_tracker
from i24_track.trajectories import to_frames

from .conftest import ScenarioRun

TOL = 1e-9
HOTA_FIELDS = ("hota", "det_a", "ass_a", "det_re", "det_pr", "ass_re", "ass_pr", "loc_a",
               "tp", "fn", "fp")


def _tracked_sequence(seed: int, steps: int = 60) -> EvalSequence:
    """Vehicles born and gone, followed by tracker ids that switch, with misses, false
    positives, confusions (contested matches), empty steps and tracker dropouts."""
    rng = np.random.default_rng(seed)
    n = 10
    birth, life = rng.integers(-20, steps, n), rng.integers(3, 60, n)
    switch_every = rng.integers(3, 30, n)
    gts, trs, sims = [], [], []
    for k in range(steps):
        if rng.random() < 0.08:                               # nobody
            gts.append([]), trs.append([]), sims.append(np.zeros((0, 0)))
            continue
        g = np.flatnonzero((birth <= k) & (k < birth + life))
        seen = rng.random(len(g)) > 0.15
        if rng.random() < 0.08:                               # the tracker drops out
            seen[:] = False
        t = np.r_[100 * g[seen] + k // switch_every[g[seen]],
                  1000 + rng.choice(50, int(rng.integers(0, 3)), replace=False)]
        s = np.zeros((len(g), len(t)))
        s[np.flatnonzero(seen), np.arange(seen.sum())] = rng.uniform(0.2, 1.0, seen.sum())
        confused = rng.random(s.shape) < 0.12
        s[confused] = np.maximum(s[confused], rng.uniform(0.0, 0.9, confused.sum()))
        perm = rng.permutation(len(t))
        gts.append(g), trs.append(t[perm]), sims.append(s[:, perm])
    return EvalSequence.from_raw(gts, trs, sims)


def _random_sequence(seed: int) -> EvalSequence:
    rng = np.random.default_rng(seed)
    gts, trs, sims = [], [], []
    for _ in range(int(rng.integers(1, 40))):
        g = rng.choice(12, int(rng.integers(0, 8)), replace=False)
        t = rng.choice(15, int(rng.integers(0, 9)), replace=False)
        s = rng.uniform(0, 1, (len(g), len(t))) * (rng.random((len(g), len(t))) < 0.35)
        gts.append(g), trs.append(t), sims.append(s)
    return EvalSequence.from_raw(gts, trs, sims)


def _assert_equal(seq: EvalSequence, got: StreamScores, threshold: float) -> None:
    want_h = hota(seq)
    for name in HOTA_FIELDS:
        np.testing.assert_allclose(getattr(got.hota, name), getattr(want_h, name), rtol=0,
                                   atol=TOL, err_msg=name)
    want_c = clear_mot(seq, threshold)
    for name, value in want_c.__dict__.items():
        assert getattr(got.clear, name) == pytest.approx(value, abs=TOL), name
    assert got.identity == identity(seq, threshold)
    want = evaluate_tracks(seq, threshold)
    assert got.recall_per_gt == pytest.approx(want.recall_per_gt, abs=TOL)
    assert got.ids_per_gt == pytest.approx(want.ids_per_gt, abs=TOL)
    assert got.num_timesteps == seq.num_timesteps


def _assert_same_scores(a: TrackScores, b: TrackScores) -> None:
    for name, value in a.__dict__.items():
        assert getattr(b, name) == pytest.approx(value, abs=TOL), name


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("threshold", [0.5, 0.1])
def test_streaming_equals_in_memory(seed: int, threshold: float) -> None:
    for seq in (_tracked_sequence(seed), _random_sequence(seed)):
        for steps, cache in ((1, 0), (7, 2**20), (1000, 0), (1000, 2**20)):
            got = evaluate_stream(lambda seq=seq, steps=steps: sequence_batches(seq, steps),
                                  threshold, cache_bytes=cache)
            _assert_equal(seq, got, threshold)


def test_high_turnover_and_large_batches() -> None:
    """A fresh truth and tracker id every step, 15,000 of each in one batch: the sorted
    (not direct) tables and the CLEAR grid split into fewer steps at a time."""
    rng = np.random.default_rng(3)
    gts, trs, pairs = [], [], []
    for k in range(300):
        g, t = 50 * k + np.arange(50), 10**7 + 50 * k + rng.permutation(50)
        keep = rng.random(50) < 0.9
        pairs.append((np.flatnonzero(keep), np.flatnonzero(keep), rng.uniform(0.05, 1, keep.sum())))
        gts.append(g), trs.append(t)
    seq = EvalSequence.from_sparse(gts, trs, pairs)
    _assert_equal(seq, evaluate_stream(lambda: sequence_batches(seq, 300), 0.5), 0.5)


def test_empty_sequences() -> None:
    for gts, trs in (([[]] * 3, [[]] * 3), ([[1, 2]] * 3, [[]] * 3), ([[]] * 3, [[4]] * 3)):
        seq = EvalSequence.from_raw(gts, trs, [np.zeros((len(g), len(t)))
                                              for g, t in zip(gts, trs, strict=True)])
        _assert_equal(seq, evaluate_stream(lambda seq=seq: sequence_batches(seq, 2)), 0.5)


@pytest.mark.parametrize("name", ["TUD-Campus", "TUD-Stadtmitte"])
def test_reproduces_the_published_mot_values(mot_reference: Path, name: str) -> None:
    want = json.loads((mot_reference / "expected_metrics.json").read_text())["metrics"][name]
    seq = mot_sequence(mot_reference / name / "gt.txt", mot_reference / name / "test.txt")
    got = evaluate_stream(lambda: sequence_batches(seq, 50))
    _assert_equal(seq, got, 0.5)
    c, i = got.clear, got.identity
    assert got.hota.summary()["hota"] == pytest.approx(want["hota_trackeval"], abs=1e-3)
    assert c.mota == pytest.approx(want["mota"], abs=1e-3)
    assert i.idf1 == pytest.approx(want["idf1"], abs=1e-3)
    assert c.idsw == want["num_switches"] and c.frag_motmetrics == want["num_fragmentations"]


@pytest.mark.parametrize("seed", range(4))
def test_agrees_with_trackeval(seed: int) -> None:
    metrics = pytest.importorskip("trackeval.metrics")
    seq = _tracked_sequence(seed)
    data = seq.to_trackeval()
    theirs_h = metrics.HOTA({"PRINT_CONFIG": False}).eval_sequence(data)
    theirs_c = metrics.CLEAR({"THRESHOLD": 0.5, "PRINT_CONFIG": False}).eval_sequence(data)
    theirs_i = metrics.Identity({"THRESHOLD": 0.5, "PRINT_CONFIG": False}).eval_sequence(data)
    got = evaluate_stream(lambda: sequence_batches(seq, 16))
    for ours, key in ((got.hota.hota, "HOTA"), (got.hota.det_a, "DetA"),
                      (got.hota.ass_a, "AssA"), (got.hota.loc_a, "LocA")):
        np.testing.assert_allclose(ours, theirs_h[key], atol=1e-6, err_msg=key)
    for ours, key in ((got.clear.mota, "MOTA"), (got.clear.idsw, "IDSW"),
                      (got.clear.frag, "Frag"), (got.clear.mt, "MT")):
        assert ours == pytest.approx(theirs_c[key], abs=1e-6), key
    assert got.identity.idf1 == pytest.approx(theirs_i["IDF1"], abs=1e-6)


def _frames(seed: int, steps: int = 120) -> tuple[list[TracksArray], list[TracksArray]]:
    """Crowded random footprints (both directions, overlapping), empty frames, missing
    tracker frames; tracker ids that persist for a while."""
    rng = np.random.default_rng(seed)
    truth, tracks = [], []

    def frame(k: int, ids: np.ndarray, x: np.ndarray) -> TracksArray:
        n = len(ids)
        return TracksArray(stamp_ns=k * 10**8, ids=ids, x=x, y=rng.uniform(0, 40, n),
                           length=rng.uniform(10, 40, n), width=rng.uniform(5, 9, n),
                           height=np.ones(n), speed=rng.normal(60, 5, n),
                           direction=rng.choice([-1, 1], n), classes=np.zeros(n),
                           confidences=np.ones(n), status=np.ones(n))

    for k in range(steps):
        g = rng.choice(40, int(rng.integers(0, 25)), replace=False)
        truth.append(frame(k, g, rng.uniform(0, 300, len(g))))
        if rng.random() < 0.9:
            t = rng.choice(40, int(rng.integers(0, 25)), replace=False) + 100 * (k // 20)
            tracks.append(frame(k, t, rng.uniform(0, 300, len(t))))
    return truth, tracks


def _per_step_pairs(a_frames: list[TracksArray], b_frames: list[TracksArray]) -> list:
    return [pairwise_iou_sparse(intervals(a.x, a.y, a.length, a.width, a.direction),
                                intervals(b.x, b.y, b.length, b.width, b.direction))
            for a, b in zip(a_frames, b_frames, strict=True)]


def test_batch_iou_gives_the_per_step_pairs_in_order() -> None:
    truth, tracks = _frames(0, 40)
    tracks = tracks[:len(truth)] + [TracksArray(stamp_ns=0)] * (len(truth) - len(tracks))
    gt, g_off = flat_frames(truth, None)
    tr, t_off = flat_frames(tracks, None)
    i, j, iou = batch_iou(footprints(gt), g_off, footprints(tr), t_off)
    step = np.searchsorted(g_off, i, side="right") - 1
    for k, (pi, pj, piou) in enumerate(_per_step_pairs(truth, tracks)):
        mine = step == k
        np.testing.assert_array_equal(i[mine] - g_off[k], pi)
        np.testing.assert_array_equal(j[mine] - t_off[k], pj)
        np.testing.assert_array_equal(iou[mine], piou)


@pytest.mark.parametrize("seed", range(3))
def test_roadway_streaming_equals_in_memory(seed: int) -> None:
    truth, tracks = _frames(seed)
    for x_range in ((-np.inf, np.inf), (50.0, 250.0)):
        want = evaluate_tracks(roadway_sequence(truth, tracks, x_range))
        for steps in (1, 7, 300):
            for cache in (0, 2**20):
                _assert_same_scores(want, stream_scores(paired_frames(truth, tracks), x_range,
                                                        steps_per_batch=steps,
                                                        cache_bytes=cache))
        # one size per track (App. 6.1) from a table, as median_sizes sets them
        sized = evaluate_tracks(roadway_sequence(truth, median_sizes(tracks), x_range))
        _assert_same_scores(sized, stream_scores(paired_frames(truth, tracks), x_range,
                                                 tracker_sizes=median_size_table(tracks)))


def _reference_trajectory_errors(truth: list[TracksArray], tracks: list[TracksArray],
                                 x_range: tuple[float, float], threshold: float = 0.1
                                 ) -> tuple[int, np.ndarray, dict[int, np.ndarray]]:
    """The per-step implementation :func:`trajectory_errors` replaced."""
    by_stamp = {t.stamp_ns: t for t in tracks}
    per_id: dict[int, list[np.ndarray]] = {}
    rows_all = []
    for gt in truth:
        tr = by_stamp.get(gt.stamp_ns)
        if tr is None or len(tr) == 0:
            continue
        g = np.flatnonzero((gt.x >= x_range[0]) & (gt.x <= x_range[1]))
        a = intervals(gt.x[g], gt.y[g], gt.length[g], gt.width[g], gt.direction[g])
        i, j, iou = pairwise_iou_sparse(a, intervals(tr.x, tr.y, tr.length, tr.width,
                                                     tr.direction))
        ok = iou >= threshold
        r, c = sparse_assignment(i[ok], j[ok], 1 - iou[ok], len(g), len(tr))
        gi = g[r]
        rows = np.column_stack([np.full(len(r), (gt.stamp_ns - truth[0].stamp_ns) / 1e9),
                                tr.x[c] - gt.x[gi], tr.y[c] - gt.y[gi],
                                tr.speed[c] - gt.speed[gi]])
        rows_all.append(rows)
        for k, vid in enumerate(gt.ids[gi].tolist()):
            per_id.setdefault(int(vid), []).append(rows[k])
    data = np.concatenate(rows_all)
    return len(data), np.abs(data[:, 1:]).mean(axis=0), {k: np.array(v)
                                                         for k, v in per_id.items()}


def test_trajectory_errors_equal_the_per_step_reference() -> None:
    truth, tracks = _frames(5)
    n, means, per_id = _reference_trajectory_errors(truth, tracks, (50.0, 250.0))
    errors, got = trajectory_errors(truth, tracks, (50.0, 250.0))
    assert errors.pairs == n
    np.testing.assert_allclose([errors.x, errors.y, errors.speed], means, rtol=1e-12)
    assert list(got) == list(per_id)
    for k, rows in per_id.items():
        np.testing.assert_array_equal(got[k], rows)
    lean, none = stream_trajectory_errors(paired_frames(truth, tracks), (50.0, 250.0),
                                          per_vehicle=False, steps_per_batch=9)
    assert none == {} and lean.pairs == n
    np.testing.assert_allclose([lean.x, lean.y, lean.speed], means, rtol=1e-12)


@pytest.mark.parametrize("cache", [0, 2**20])
def test_one_reading_gives_scores_and_errors(cache: int) -> None:
    truth, tracks = _frames(6)
    x_range = (50.0, 250.0)
    both = stream_evaluation(paired_frames(truth, tracks), x_range, per_vehicle=True,
                             steps_per_batch=13, cache_bytes=cache)
    _assert_same_scores(evaluate_tracks(roadway_sequence(truth, tracks, x_range)), both.scores)
    n, means, per_id = _reference_trajectory_errors(truth, tracks, x_range)
    assert both.errors.pairs == n and list(both.per_vehicle) == list(per_id)
    np.testing.assert_allclose([both.errors.x, both.errors.y, both.errors.speed], means,
                               rtol=1e-12)


def test_default_scenario_scores_are_the_in_memory_ones(default_run: ScenarioRun) -> None:
    stamps = [t.stamp_ns for t in default_run.truth]
    tracks = to_frames(run_tracker(make_tracker("sort"), default_run.frames), stamps)
    want = evaluate_tracks(roadway_sequence(default_run.truth, median_sizes(tracks),
                                            default_run.covered))
    _assert_same_scores(want, score_tracks(default_run.truth, tracks, default_run.covered))
    whole = (stamps[0], stamps[-1])            # the CLIs' protocol on frames: the same
    _assert_same_scores(want, score_frames(default_run.truth, tracks, whole,
                                           default_run.covered))
    cut = score_frames(default_run.truth, tracks, (stamps[100], stamps[-1]),
                       default_run.covered)    # App. 6.1 rule 1: the truth within the range
    assert cut.recall != want.recall


def _reference_median_sizes(frames: list[TracksArray]) -> list[TracksArray]:
    """The lexsort implementation :func:`median_sizes` replaced."""
    ids = np.concatenate([f.ids for f in frames]).astype(np.int64)
    uniq, inverse = np.unique(ids, return_inverse=True)
    medians = {}
    for name in ("length", "width", "height"):
        values = np.concatenate([getattr(f, name) for f in frames]).astype(np.float64)
        order = np.lexsort((values, inverse))
        starts = np.searchsorted(inverse[order], np.arange(len(uniq)))
        counts = np.bincount(inverse, minlength=len(uniq))
        medians[name] = 0.5 * (values[order][starts + (counts - 1) // 2]
                               + values[order][starts + counts // 2])
    out, offset = [], 0
    for f in frames:
        k = inverse[offset:offset + len(f)]
        offset += len(f)
        out.append(dataclasses.replace(f, **{n: m[k] for n, m in medians.items()}))
    return out


@pytest.mark.parametrize("case", ["small ids", "large ids", "zeros and nan"])
def test_median_sizes_equal_the_lexsort_reference(case: str) -> None:
    _, tracks = _frames(7)
    rng = np.random.default_rng(7)
    if case == "large ids":
        tracks = [dataclasses.replace(f, ids=f.ids + np.uint64(2**40)) for f in tracks]
    if case == "zeros and nan":
        tracks = [dataclasses.replace(f, length=np.where(rng.random(len(f)) < 0.1, 0.0,
                                                         f.length),
                                      height=np.where(rng.random(len(f)) < 0.1, np.nan,
                                                      f.height)) for f in tracks]
    for got, want in zip(median_sizes(tracks), _reference_median_sizes(tracks), strict=True):
        for name in ("ids", "length", "width", "height"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    with pytest.raises(ValueError, match="missing from the size table"):
        median_size_table(tracks[:1]).apply(tracks[1])


def test_duplicate_ids_and_a_source_that_cannot_restart() -> None:
    with pytest.raises(ValueError, match="timestep 1: duplicate truth ids"):
        evaluate_stream(lambda: iter([StepBatch.from_steps([[1], [2, 2]], [[5], [5]],
                                                           [_no_pairs()] * 2)]))
    with pytest.raises(ValueError, match="timestep 0: duplicate tracker ids"):
        evaluate_stream(lambda: iter([StepBatch.from_steps([[1]], [[3, 3]], [_no_pairs()])]))
    seq = _tracked_sequence(0)
    once: Iterator[StepBatch] = sequence_batches(seq, 10)
    with pytest.raises(ValueError, match="fresh iterator"):
        evaluate_stream(lambda: once, cache_bytes=0)


def _no_pairs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)


def test_step_batch_refuses_inconsistent_pairs() -> None:
    one = np.array([1])
    with pytest.raises(ValueError, match="within a step"):
        StepBatch(np.array([1, 2]), np.array([0, 1, 2]), np.array([7, 8]), np.array([0, 1, 2]),
                  np.array([0]), np.array([1]), np.array([0.5]))
    with pytest.raises(ValueError, match="finite and > 0"):
        StepBatch(one, np.array([0, 1]), one, np.array([0, 1]), np.array([0]), np.array([0]),
                  np.array([np.nan]))
    with pytest.raises(ValueError, match="offsets"):
        StepBatch(one, np.array([0, 2]), one, np.array([0, 1]), np.zeros(0, int),
                  np.zeros(0, int), np.zeros(0))


def test_id_index_numbers_by_first_appearance_in_both_modes() -> None:
    rng = np.random.default_rng(0)
    index = IdIndex()
    seen: dict[int, int] = {}
    for part in (rng.integers(0, 100, 50), rng.integers(0, 2**21, 50),
                 np.array([2**40, -5, 7]), rng.integers(-(2**62), 2**62, 50),
                 rng.integers(0, 100, 50)):
        got = index.lookup(part)
        for v in np.unique(part[~np.isin(part, list(seen))]).tolist():
            seen[v] = len(seen)
        np.testing.assert_array_equal(got, [seen[v] for v in part.tolist()])
    raw = index.raw_ids()
    np.testing.assert_array_equal(raw, list(seen))
    np.testing.assert_array_equal(index.sorted_rank(), np.argsort(np.argsort(raw)))


def test_keyed_sums_equal_a_grouped_sum() -> None:
    rng = np.random.default_rng(1)
    sums = KeyedSums(2)
    keys, values = [], []
    for _ in range(30):
        k = rng.integers(0, 200, int(rng.integers(0, 40)))
        v = rng.normal(size=(len(k), 2))
        sums.add(k, v)
        keys.append(k), values.append(v)
    k_all, v_all = np.concatenate(keys), np.concatenate(values)
    uniq, inv = np.unique(k_all, return_inverse=True)
    want = np.zeros((len(uniq), 2))
    np.add.at(want, inv, v_all)
    got_keys, got = sums.result()
    np.testing.assert_array_equal(got_keys, uniq)
    np.testing.assert_allclose(got, want, atol=1e-12)

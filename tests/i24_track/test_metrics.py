"""HOTA, CLEAR MOT and identity metrics: toy answers, the published MOTChallenge values
(py-motmetrics / TrackEval on TUD-Campus and TUD-Stadtmitte) and TrackEval itself."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from i24_track.metrics import EvalSequence, clear_mot, hota, identity
from i24_track.metrics.mot_files import mot_sequence

SEQUENCES = ("TUD-Campus", "TUD-Stadtmitte")


def test_perfect_tracking_scores_one() -> None:
    seq = EvalSequence.from_raw([[1, 2]] * 5, [[7, 9]] * 5, [np.eye(2)] * 5)
    assert hota(seq).summary()["hota"] == pytest.approx(1.0)
    assert clear_mot(seq).mota == 1.0 and identity(seq).idf1 == 1.0


def test_one_identity_switch_by_hand() -> None:
    seq = EvalSequence.from_raw([[1]] * 4, [[10], [10], [20], [20]], [np.ones((1, 1))] * 4)
    clear = clear_mot(seq)
    assert (clear.tp, clear.idsw, clear.mota) == (4, 1, 0.75)
    ident = identity(seq)
    assert (ident.idtp, ident.idfn, ident.idfp, ident.idf1) == (2, 2, 2, 0.5)
    h = hota(seq)
    np.testing.assert_allclose(h.det_a, 1.0)
    np.testing.assert_allclose(h.ass_a, 0.5)   # each match: TPA 2 / (2 + FNA 2 + FPA 0)
    assert h.summary()["hota"] == pytest.approx(np.sqrt(0.5))


def test_misses_and_false_positives_by_hand() -> None:
    # truth 1 in 2 steps, a tracker box overlapping at IoU 0.6 in step 0 only, a stray box
    seq = EvalSequence.from_raw([[1], [1]], [[5, 6], []], [np.array([[0.6, 0.0]]),
                                                          np.zeros((1, 0))])
    clear = clear_mot(seq)
    assert (clear.tp, clear.fn, clear.fp) == (1, 1, 1)
    assert clear.motp == pytest.approx(0.6)
    h = hota(seq)
    # alphas <= 0.6 match: DetA = 1 / 3; above: 0
    assert h.det_a[np.isclose(np.arange(0.05, 0.99, 0.05), 0.6)][0] == pytest.approx(1 / 3)
    assert h.det_a[-1] == 0.0


def test_duplicate_ids_in_a_step_are_refused() -> None:
    with pytest.raises(ValueError, match="timestep 0: duplicate tracker ids"):
        EvalSequence.from_raw([[1]], [[3, 3]], [np.ones((1, 2))])


@pytest.mark.parametrize("name", [*SEQUENCES, "OVERALL"])
def test_reproduces_the_published_mot_values(mot_reference: Path, name: str) -> None:
    expected = json.loads((mot_reference / "expected_metrics.json").read_text())["metrics"]
    names = SEQUENCES if name == "OVERALL" else (name,)
    seqs = [mot_sequence(mot_reference / n / "gt.txt", mot_reference / n / "test.txt")
            for n in names]
    c = [clear_mot(s) for s in seqs]
    i = [identity(s) for s in seqs]
    tp, fn, fp = (sum(getattr(r, k) for r in c) for k in ("tp", "fn", "fp"))
    idsw = sum(r.idsw for r in c)
    idtp, idfn, idfp = (sum(getattr(r, k) for r in i) for k in ("idtp", "idfn", "idfp"))
    got = {
        "mota": (tp - fp - idsw) / (tp + fn), "recall": tp / (tp + fn),
        "precision": tp / (tp + fp),
        "motp_distance": sum(r.tp - r.motp_sum for r in c) / tp,
        "idf1": 2 * idtp / (2 * idtp + idfn + idfp), "idp": idtp / (idtp + idfp),
        "idr": idtp / (idtp + idfn), "num_false_positives": fp, "num_misses": fn,
        "num_switches": idsw, "num_fragmentations": sum(r.frag_motmetrics for r in c),
        "mostly_tracked": sum(r.mt for r in c), "partially_tracked": sum(r.pt for r in c),
        "mostly_lost": sum(r.ml for r in c), "num_unique_objects": sum(r.num_gt_ids for r in c),
    }
    if name != "OVERALL":
        got["hota_trackeval"] = hota(seqs[0]).summary()["hota"]
    want = expected[name]
    for key, value in got.items():
        assert value == pytest.approx(want[key], abs=1e-3), key


def _random_sequence(seed: int) -> EvalSequence:
    rng = np.random.default_rng(seed)
    gts, trs, sims = [], [], []
    for _ in range(int(rng.integers(1, 25))):
        g = rng.choice(12, int(rng.integers(0, 8)), replace=False)
        t = rng.choice(15, int(rng.integers(0, 9)), replace=False)
        s = rng.uniform(0, 1, (len(g), len(t))) * (rng.random((len(g), len(t))) < 0.4)
        gts.append(g)
        trs.append(t)
        sims.append(s)
    return EvalSequence.from_raw(gts, trs, sims)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_agrees_with_trackeval(seed: int) -> None:
    metrics = pytest.importorskip("trackeval.metrics")
    seq = _random_sequence(seed)
    data = seq.to_trackeval()
    theirs_h = metrics.HOTA({"PRINT_CONFIG": False}).eval_sequence(data)
    theirs_c = metrics.CLEAR({"THRESHOLD": 0.5, "PRINT_CONFIG": False}).eval_sequence(data)
    theirs_i = metrics.Identity({"THRESHOLD": 0.5, "PRINT_CONFIG": False}).eval_sequence(data)
    h = hota(seq)
    for ours, key in ((h.hota, "HOTA"), (h.det_a, "DetA"), (h.ass_a, "AssA"),
                      (h.det_re, "DetRe"), (h.det_pr, "DetPr"), (h.ass_re, "AssRe"),
                      (h.ass_pr, "AssPr"), (h.loc_a, "LocA")):
        np.testing.assert_allclose(ours, theirs_h[key], atol=1e-6, err_msg=key)
    c = clear_mot(seq)
    pairs = [(c.idsw, "IDSW"), (c.fp, "CLR_FP"), (c.fn, "CLR_FN")]
    if seq.num_gt_dets and seq.num_tracker_dets:  # TrackEval leaves the rest 0 otherwise
        pairs += [(c.mota, "MOTA"), (c.motp, "MOTP"), (c.mt, "MT"), (c.pt, "PT"),
                  (c.ml, "ML"), (c.frag, "Frag")]
    for ours, key in pairs:
        assert ours == pytest.approx(theirs_c[key], abs=1e-6), key
    i = identity(seq)
    assert i.idf1 == pytest.approx(theirs_i["IDF1"], abs=1e-6)
    assert i.idp == pytest.approx(theirs_i["IDP"], abs=1e-6)

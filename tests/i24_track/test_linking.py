"""Offline linking (issue #19 item 3): tracklets, candidate links, the matching, chains, the
rebuilt table, the CLI, and a regression pin on the default scenario."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from i24_msgs_py.arrays import TracksArray, TrackStatus
from i24_msgs_py.bag import BagWriter
from i24_msgs_py.topics import TRACKS_TOPIC
from i24_track.batch import run_tracker
from i24_track.evaluate import score_tracks
from i24_track.linking.bags import read_table
from i24_track.linking.cli import main_link
from i24_track.linking.linker import LinkConfig, Links, chain_roots
from i24_track.linking.relink import link_frames
from i24_track.linking.tracklets import Tracklets
from i24_track.sparse_matching import max_weight_matching
from i24_track.state_table import states_by_track
from i24_track.trackers import make_tracker
from i24_track.trajectories import to_frames

from .conftest import ScenarioRun

_T0 = 1_700_000_000_000_000_000
_STEP = 100_000_000


def _frames(vehicles: list[tuple[int, float, float, float, int, int]], steps: int
            ) -> list[TracksArray]:
    """Frames of straight-line tracks: (id, x0 at step 0, y, speed ft/s, first step, last
    step), every state measured."""
    out = []
    for k in range(steps):
        rows = [(i, x0 + v * k * 0.1, y, v) for i, x0, y, v, a, b in vehicles if a <= k <= b]
        n = len(rows)
        ids, x, y, v = (np.array(c) for c in zip(*rows, strict=True)) if n else \
            (np.zeros(0),) * 4
        out.append(TracksArray(
            stamp_ns=_T0 + k * _STEP, ids=ids.astype(np.uint64), x=x.astype(np.float64),
            y=y.astype(np.float32), length=np.full(n, 15.0, np.float32),
            width=np.full(n, 6.0, np.float32), height=np.full(n, 5.0, np.float32),
            speed=v.astype(np.float32), direction=np.ones(n, np.int8),
            classes=np.zeros(n, np.uint8), confidences=np.ones(n, np.float32),
            status=np.full(n, TrackStatus.CONFIRMED, np.uint8)))
    return out


def test_a_gap_is_bridged_and_filled_on_the_line() -> None:
    """One vehicle at 60 ft/s lost for 3 s (ids 1 then 2) beside another in the next lane
    (id 3, the same speed): 1 and 2 are linked, 3 is not, and the 29 missing stamps are
    filled on the vehicle's line."""
    frames = _frames([(1, 100.0, 6.0, 60.0, 0, 40), (2, 100.0, 6.0, 60.0, 71, 120),
                      (3, 130.0, 18.0, 60.0, 0, 120)], 121)
    for smooth in (False, True):
        linked, result = link_frames(frames, smooth=smooth)
        assert (len(result.links), result.tracklets, result.trajectories) == (1, 3, 2)
        assert {int(i) for f in linked for i in f.ids} == {1, 3}
        gap = [f for f in linked[41:71]]
        assert all(len(f) == 2 for f in gap)
        x = np.array([f.x[f.ids == 1][0] for f in gap])
        expect = 100.0 + 60.0 * np.arange(41, 71) * 0.1
        np.testing.assert_allclose(x, expect, atol=0.05 if smooth else 1e-6)
        status = np.array([f.status[f.ids == 1][0] for f in gap])
        assert np.all(status == TrackStatus.LOST)


def test_no_link_beyond_the_gates() -> None:
    """A start too far along the road, in another lane, too late or in the other
    direction continues nothing."""
    base = [(1, 100.0, 6.0, 60.0, 0, 40)]
    for start in [(2, 300.0, 6.0, 60.0, 71, 120),     # 200 ft ahead of where it would be
                  (2, 100.0, 30.0, 60.0, 71, 120),    # two lanes over
                  (2, 100.0, 6.0, 60.0, 200, 240)]:   # 16 s later
        _, result = link_frames(_frames(base + [start], 241))
        assert len(result.links) == 0, start


def test_the_matching_takes_the_cheaper_pairing() -> None:
    """Two vehicles lost at once and found again: each end goes to its own vehicle's start,
    not crossed, though each start is within the other's gate."""
    frames = _frames([(1, 100.0, 6.0, 60.0, 0, 40), (2, 112.0, 7.0, 60.0, 0, 40),
                      (3, 100.0, 6.0, 60.0, 51, 100), (4, 112.0, 7.0, 60.0, 51, 100)], 101)
    _, result = link_frames(frames)
    table = states_by_track(frames)
    ids = Tracklets.from_table(table).ids
    pairs = {(int(ids[a]), int(ids[b])) for a, b in zip(result.links.before,
                                                       result.links.after, strict=True)}
    assert pairs == {(1, 3), (2, 4)}


def test_overlapping_duplicates_merge_into_one_row_per_stamp() -> None:
    """A duplicate born 1 s before the first track died, 1 ft beside it: one trajectory,
    one row per stamp, the overlap averaged."""
    frames = _frames([(1, 100.0, 6.0, 60.0, 0, 50), (2, 100.0, 7.0, 60.0, 40, 100)], 101)
    linked, result = link_frames(frames, smooth=False)
    assert len(result.links) == 1 and result.trajectories == 1
    assert all(len(f) == 1 for f in linked)
    assert linked[45].y[0] == pytest.approx(6.5)


def test_chain_roots_follow_the_links() -> None:
    links = Links(np.array([0, 2, 3]), np.array([2, 3, 5]), np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(chain_roots(6, links), [0, 1, 0, 0, 4, 0])


@pytest.mark.parametrize("seed", range(5))
def test_sparse_matching_equals_the_dense_optimum(seed: int) -> None:
    """max_weight_matching's total equals scipy's dense assignment of the same weights."""
    rng = np.random.default_rng(seed)
    n_rows, n_cols = 12, 9
    pairs = [(i, j) for i, j in itertools.product(range(n_rows), range(n_cols))
             if rng.random() < 0.35]
    i, j = (np.array(c) for c in zip(*pairs, strict=True))
    w = rng.uniform(-1, 5, len(i))
    at = max_weight_matching(i, j, w, n_cols)
    assert len(set(i[at])) == len(at) and len(set(j[at])) == len(at)
    dense = np.zeros((n_rows, n_cols))
    dense[i, j] = np.maximum(w, 0)
    r, c = linear_sum_assignment(dense, maximize=True)
    assert w[at].sum() == pytest.approx(dense[r, c].sum(), abs=1e-9)


def test_bad_link_config_is_refused() -> None:
    with pytest.raises(ValueError, match="max_gap_s"):
        LinkConfig(max_gap_s=-1.0)


def test_cli_links_a_bag_and_refuses_bad_input(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    frames = _frames([(1, 100.0, 6.0, 60.0, 0, 40), (2, 100.0, 6.0, 60.0, 71, 120)], 121)
    bag = tmp_path / "tracks"
    writer = BagWriter(bag)
    for f in frames:
        writer.write(TRACKS_TOPIC, f.stamp_ns, f)
    writer.close()
    assert main_link([str(bag), "--out", str(tmp_path / "linked"), "--quiet"]) == 0
    table, grid = read_table(tmp_path / "linked")
    assert set(table["ids"].tolist()) == {1} and len(grid) == 121
    assert len(table["ids"]) == 121
    bad = tmp_path / "bad.yaml"
    bad.write_text("max_gap: 3\n")
    assert main_link([str(bag), "--out", str(tmp_path / "x"), "--link-config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "max_gap" in err and "unknown key" in err
    assert not (tmp_path / "x").exists()


#: ByteTrack-L2 on the default scenario (seed 0): (HOTA online, HOTA linked, IDs/GT linked)
LINK_PIN = (0.5183, 0.6209, 1.143)


def test_linking_pin_on_the_default_scenario(default_run: ScenarioRun) -> None:
    stamps = [t.stamp_ns for t in default_run.truth]
    frames = to_frames(run_tracker(make_tracker("bytetrack_l2"), default_run.frames), stamps)
    online = score_tracks(default_run.truth, frames, default_run.covered)
    linked = score_tracks(default_run.truth, link_frames(frames)[0], default_run.covered)
    assert online.hota == pytest.approx(LINK_PIN[0], abs=0.02)
    assert linked.hota == pytest.approx(LINK_PIN[1], abs=0.02)
    assert linked.ids_per_gt == pytest.approx(LINK_PIN[2], abs=0.05)
    assert linked.hota > online.hota + 0.08 and linked.idsw < online.idsw / 2


def test_smoothing_in_batches_equals_one_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    """Trajectories smoothed whole in small batches give the rows of one pass."""
    from i24_track.linking import relink

    frames = _frames([(1, 100.0, 6.0, 60.0, 0, 40), (2, 100.0, 6.0, 60.0, 71, 120),
                      (3, 130.0, 18.0, 55.0, 0, 120), (4, 400.0, 30.0, 70.0, 20, 90)], 121)
    one, _ = link_frames(frames)
    monkeypatch.setattr(relink, "SMOOTH_BATCH_ROWS", 50)
    batched, _ = link_frames(frames)
    for a, b in zip(one, batched, strict=True):
        np.testing.assert_array_equal(a.ids, b.ids)
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-9)


def test_track_with_link_writes_only_the_linked_bag(default_run: ScenarioRun,
                                                    tmp_path: Path) -> None:
    """``i24-track --link``: the linked tracks in OUT (fewer ids than online), their
    source recorded, no online bag left beside it; a bad link config fails first."""
    from i24_track.cli import main_track

    online, linked = tmp_path / "online", tmp_path / "linked"
    args = [str(default_run.bag), "--tracker", "sort", "--quiet"]
    assert main_track([*args, "--out", str(online)]) == 0
    assert main_track([*args, "--out", str(linked), "--link"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["linked", "online"]
    ids_online = set(read_table(online)[0]["ids"].tolist())
    ids_linked = set(read_table(linked)[0]["ids"].tolist())
    assert ids_linked < ids_online and len(ids_linked) < 0.8 * len(ids_online)
    source = json.loads((linked / "source.json").read_text())
    assert source["tracker"] == "sort" and source["smoothed"] is True
    bad = tmp_path / "bad.yaml"
    bad.write_text("max_cost: -1\n")
    assert main_track([*args, "--out", str(tmp_path / "x"), "--link", "--link-config",
                       str(bad)]) == 2
    assert not (tmp_path / "x").exists()

"""The streamed GPS protocol (issue #15) equals the in-memory one (:func:`score_gps`) on
seeded scenarios: the resampling bit for bit, the sizes exactly, the scores to 1e-9."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.eval_stream import stream_size_table
from i24_track.evaluate import trajectory_errors
from i24_track.gps_stream import SEED_PROTOCOL, prepare_gps, stream_score_gps
from i24_track.grid_pending import PendingGrid
from i24_track.grid_resample import BridgeScan, ResampleError, interp_between, resample
from i24_track.metrics.sizes import median_size_table
from i24_track.protocol import GpsProtocol, eval_grid, interpolate_frames, score_gps
from i24_track.split_sizes import SplitRuns, with_exact_sizes
from i24_track.state_table import STATE_COLUMNS

S = 1_000_000_000
_TOL = 1e-9


def _frame(stamp: int, ids: np.ndarray, x: np.ndarray, rng: np.random.Generator,
           size: tuple[float, float, float] = (15.0, 6.0, 5.0), y: float | None = None,
           speed: np.ndarray | None = None) -> TracksArray:
    n = len(ids)
    jitter = lambda s: (s * rng.uniform(0.9, 1.1, n)).astype(np.float32)  # noqa: E731
    return TracksArray(
        stamp_ns=int(stamp), ids=np.asarray(ids, np.uint64), x=np.asarray(x, float),
        y=np.full(n, 6.0, np.float32) if y is None else (y + rng.normal(0, 0.3, n)),
        length=jitter(size[0]), width=jitter(size[1]), height=jitter(size[2]),
        speed=np.full(n, 80.0) if speed is None else speed, direction=np.ones(n),
        classes=rng.integers(0, 4, n), confidences=rng.random(n), status=rng.integers(0, 3, n))


def _scenario(seed: int) -> tuple[list[TracksArray], list[TracksArray], tuple[int, int]]:
    """GPS of a few vehicles (~1 Hz, gaps, one past the x range), tracks of every vehicle
    (10 Hz on another clock, noise, id changes, dropouts and returns, duplicate stamps)."""
    rng = np.random.default_rng(seed)
    n_veh, dur = 12, 30.0
    x0 = rng.uniform(-500, 20_000, n_veh)
    x0[0] = 22_950.0                                   # leaves the x range
    v = rng.uniform(40, 90, n_veh)
    gps_ids = np.flatnonzero(rng.random(n_veh) < 0.5)
    gps_ids = np.r_[0, gps_ids[gps_ids > 0]]
    truth = []
    t = 0
    while t < dur * S:
        t += int(rng.uniform(0.3, 2.6) * S)            # GPS: irregular, gaps up to 2.6 s
        sel = gps_ids[rng.random(len(gps_ids)) < 0.85]
        ts = t / S
        truth.append(_frame(t, sel + 1, x0[sel] + v[sel] * ts, rng, y=6.0,
                            speed=v[sel].astype(np.float32)))
    tracks = []
    ids = np.arange(n_veh) + 100
    offset = int(rng.integers(1, 9)) * S // 100       # camera clock
    for k in range(int(dur * 10) + 5):
        stamp = offset + k * S // 10
        ts = stamp / S
        if rng.random() < 0.05:                        # an id change
            ids[rng.integers(n_veh)] += 1000
        seen = rng.random(n_veh) < (0.2 if (k // 30) % 4 == 3 else 0.9)   # dropouts
        sel = np.flatnonzero(seen)
        x = x0[sel] + v[sel] * ts + rng.normal(0, 1.5, len(sel))
        tracks.append(_frame(stamp, ids[sel], x, rng, y=6.0,
                             speed=(v[sel] + rng.normal(0, 2, len(sel))).astype(np.float32)))
        if rng.random() < 0.03 and len(sel):           # a second frame of the same stamp
            tracks.append(tracks[-1].select(np.arange(len(sel))[:2]))
        if rng.random() < 0.03:
            tracks.append(TracksArray(stamp_ns=stamp))
    det = (int(rng.uniform(0, 3) * S), int(rng.uniform(24, 33) * S))
    return truth, tracks, det


def _streamed(truth, tracks, det, protocol=SEED_PROTOCOL, **kw):
    return stream_score_gps(lambda: iter(truth), lambda: iter(tracks), det, protocol, **kw)


def _assert_scores_equal(a, b) -> None:
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, int):
            assert x == y, f.name
        else:
            assert x == pytest.approx(y, abs=_TOL, nan_ok=True), f.name


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("protocol", [GpsProtocol(), GpsProtocol(median_size=False),
                                      GpsProtocol(unlabeled=False),
                                      GpsProtocol(x_range=(1000.0, 15_000.0), step_s=0.2)])
def test_streamed_scores_equal_score_gps(seed: int, protocol: GpsProtocol) -> None:
    truth, tracks, det = _scenario(seed)
    want, gt, tr = score_gps(truth, tracks, det, protocol)
    got = _streamed(truth, tracks, det, protocol, keep_frames=True, max_wait_s=1.0)
    _assert_scores_equal(got.evaluation.scores, want)
    assert got.steps == len(gt)
    assert got.truth == gt and got.tracks == tr                # frame for frame, exactly
    errors, _ = trajectory_errors(gt, tr, protocol.x_range)
    assert dataclasses.astuple(got.evaluation.errors) == pytest.approx(
        dataclasses.astuple(errors), abs=_TOL)


@pytest.mark.parametrize("wait_s", [0.05, 0.5, 5.0])
def test_the_wait_only_moves_work_between_the_passes(wait_s: float) -> None:
    truth, tracks, det = _scenario(3)
    want = score_gps(truth, tracks, det)[0]
    got = _streamed(truth, tracks, det, max_wait_s=wait_s)
    _assert_scores_equal(got.evaluation.scores, want)


def test_protocol_rule_scenarios_score_alike() -> None:
    """The rule tests' scenarios (tests/i24_track/test_protocol.py)."""
    from tests.i24_track.test_protocol import _perfect_tracks, vehicles
    t = np.arange(0, 4.01, 0.1)
    truth = vehicles(t, [1, 2], [1000.0, 1500.0])
    first = vehicles(t[t < 2], [100, 200], [1000.0, 1500.0])
    second = vehicles(t[t >= 2], [300, 200], [1000.0, 1500.0])
    gap = vehicles(np.array([0.0, 1.0, 2.5, 3.0]), [1], [500.0])
    cases = [(truth, first + second, (0, 4 * S)),
             (gap, _perfect_tracks(np.arange(-0.07, 3.1, 0.1), [500.0]), (0, 3 * S)),
             (truth, [f for f in first + second if f.stamp_ns <= 3 * S], (0, 4 * S))]
    for gps, tracks, det in cases:
        _assert_scores_equal(_streamed(gps, tracks, det).evaluation.scores,
                             score_gps(gps, tracks, det)[0])


@pytest.mark.parametrize("seed", range(4))
def test_resampling_is_interpolate_frames_bit_for_bit(seed: int) -> None:
    truth, tracks, _ = _scenario(seed)
    for frames in (truth, tracks):
        grid = eval_grid(frames[0].stamp_ns - S, frames[-1].stamp_ns + S)
        scan = BridgeScan("test", 0.25)
        for f in frames:
            scan.add(f)
        got = list(resample(iter(frames), grid, scan.result(), "test", 0.25))
        assert got == interpolate_frames([f for f in frames if len(f)], grid)


def test_interp_between_is_np_interp() -> None:
    rng = np.random.default_rng(0)
    t = np.sort(rng.choice(10**10, 50, replace=False)).astype(np.int64) + 7 * S
    v = np.r_[rng.normal(0, 1e3, 48), np.inf, np.inf]
    at = np.sort(rng.integers(t[0], t[-1], 400))
    j = np.searchsorted(t, at, side="right") - 1
    got = interp_between(t[j], t[j + 1], v[j], v[j + 1], at, np.full(len(at), t[0]))
    want = np.interp((at - t[0]).astype(float), (t - t[0]).astype(float), v)
    assert np.array_equal(got, want, equal_nan=True)


@pytest.mark.parametrize("seed", range(4))
def test_split_runs_make_the_chunked_medians_exact(seed: int) -> None:
    _, tracks, _ = _scenario(seed)
    runs = SplitRuns(chunk=7)
    for f in tracks:
        runs.add(f)
    chunked = stream_size_table(iter(tracks), chunk=7)
    exact = with_exact_sizes(chunked, runs.ids(), lambda: iter(tracks))
    want = median_size_table(tracks)
    assert len(runs.ids()) > 0
    assert np.array_equal(exact.ids, want.ids)
    for k in ("length", "width", "height"):
        assert np.array_equal(getattr(exact, k), getattr(want, k))
    unsplit = ~np.isin(want.ids, runs.ids())
    assert np.array_equal(chunked.length[unsplit], want.length[unsplit])


def test_errors_name_the_stream() -> None:
    truth, tracks, det = _scenario(0)
    with pytest.raises(I24Error, match="gps.bag: a frame at .* ns after one at"):
        prepare_gps(lambda: iter(truth[::-1]), lambda: iter(tracks), det,
                    names=("gps.bag", "tracks.bag"))
    with pytest.raises(I24Error, match="gps.bag: the truth holds no state"):
        prepare_gps(lambda: iter([TracksArray(stamp_ns=0)]), lambda: iter(tracks), det,
                    names=("gps.bag", "tracks.bag"))
    with pytest.raises(I24Error, match="do not overlap"):
        prepare_gps(lambda: iter(truth), lambda: iter(tracks), (100 * S, 200 * S))
    readings = [tracks, tracks[::2]]                   # the second reading lost frames
    pairs = prepare_gps(lambda: iter(truth), lambda: iter(readings.pop(0)), det,
                        max_wait_s=0.05, names=("gps.bag", "tracks.bag"))
    with pytest.raises(ResampleError, match="tracks.bag: track"):
        list(pairs())


def _cols(ids: list[int]) -> dict[str, np.ndarray]:
    f = _frame(0, np.array(ids), np.arange(len(ids), dtype=float), np.random.default_rng(0))
    return {k: getattr(f, k) for k in STATE_COLUMNS}


def test_pending_grid_pops_in_order_sorted_by_id() -> None:
    grid = np.arange(4, dtype=np.int64) * S
    p = PendingGrid(grid)
    p.add(np.array([2, 0, 2]), _cols([9, 5, 3]))
    got = list(p.pop_before(2 * S))
    assert [f.stamp_ns for f in got] == [0, S] and got[0].ids.tolist() == [5]
    assert len(got[1]) == 0
    with pytest.raises(I24Error, match="complete"):
        p.add(np.array([1]), _cols([1]))
    rest = list(p.pop_before(None))
    assert rest[0].ids.tolist() == [3, 9] and len(rest) == 2

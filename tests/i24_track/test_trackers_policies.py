"""Association policies (cost, solver, cascade registries), the track table and injected
class size priors."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray
from i24_msgs_py.classes import MEAN_SIZE_FT, VehicleClass
from i24_msgs_py.errors import FieldError, I24Error
from i24_track.kalman import KalmanParams, class_size_table
from i24_track.trackers import (
    CASCADES,
    COSTS,
    SOLVERS,
    TRACKER_NAMES,
    KalmanTracker,
    OracleCascade,
    TrackTable,
    UnknownPolicyError,
    load_tracker_config,
    make_tracker,
    tracker_config,
)
from i24_track.trackers.births import Footprints
from i24_track.trackers.config import TrackerConfig

S = 100_000_000  # 0.1 s in ns


def boxes(stamp: int, x: list[float], y: list[float], conf: list[float],
          length: float = 15.0, cls: int = 0) -> RoadwayBoxesArray:
    n = len(x)
    return RoadwayBoxesArray(
        stamp_ns=stamp, x=x, y=y, length=[length] * n, width=[6.0] * n, height=[5.0] * n,
        direction=[1] * n, classes=[cls] * n, confidences=conf,
        camera_ids=np.array(["C"] * n, dtype=object))


def center_x_cost(tracks: Footprints, boxes: Footprints, config: TrackerConfig,
                  speed: np.ndarray | None, lag_s: np.ndarray | None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A toy cost: |dx| of the footprint centres (ft) within ``max_distance_ft``, same
    direction and lane (|dy| < 6 ft); y differences cost nothing."""
    tc = tracks[0] + 0.5 * tracks[4] * tracks[2]
    bc = boxes[0] + 0.5 * boxes[4] * boxes[2]
    d = np.abs(tc[:, None] - bc[None, :])
    ok = (d <= config.max_distance_ft) & (tracks[4][:, None] == boxes[4][None, :])
    ok &= np.abs(tracks[1][:, None] - boxes[1][None, :]) < 6.0
    i, j = np.nonzero(ok)
    return i.astype(np.int64), j.astype(np.int64), d[i, j].astype(np.float64)


@pytest.fixture
def center_x() -> Iterator[str]:
    COSTS.register("center_x", center_x_cost)      # the one registration call
    yield "center_x"
    COSTS.unregister("center_x")


def _weave(trk: KalmanTracker) -> list[int]:
    """A car at 110 ft/s whose boxes swing 5 ft across (a far camera's y): the ids out."""
    out = []
    for k in range(5):
        out += trk.update(boxes(k * S, [11.0 * k], [20.0 + 5.0 * (k % 2)], [0.9])).ids.tolist()
    return out


def test_a_registered_cost_runs_in_a_preset(center_x: str, tmp_path: Path) -> None:
    preset = tmp_path / "center_x.yaml"
    preset.write_text("name: center_x\nassociation: single\nmetric: center_x\n"
                      "solver: hungarian\nmotion: kalman\nmin_confidence: 0.5\n"
                      "max_distance_ft: 4.0\nmin_length: 1\n")
    config = load_tracker_config(preset)
    assert config.metric == "center_x"
    assert _weave(KalmanTracker(config)) == [0, 0, 0, 0]        # one track throughout
    # footprint-centre L2 with the same gate loses the car at every swing
    assert _weave(KalmanTracker(config.replace(metric="l2"))) == []
    # a shipped preset can name it too
    trk = make_tracker("bytetrack_l2", metric=center_x, max_distance_ft=4.0, min_length=1)
    assert _weave(trk) == [0, 0, 0, 0] and [t.id for t in trk.finish()] == [0]


def test_bad_policy_names_list_the_valid_ones() -> None:
    with pytest.raises(UnknownPolicyError,
                       match=r"tracker sort: metric must be one of iou, l2, got 'nope'"):
        tracker_config("sort", metric="nope")
    with pytest.raises(UnknownPolicyError, match=r"solver must be one of greedy, hungarian"):
        make_tracker("sort", solver="auction")
    with pytest.raises(UnknownPolicyError,
                       match=r"association must be one of byte, oracle, single, got 'deep'"):
        TrackerConfig(association="deep")
    with pytest.raises(I24Error, match=r"metric must be one of iou, l2"):
        COSTS.get("mahalanobis")
    err = UnknownPolicyError("metric", "x", COSTS.names())
    assert isinstance(err, I24Error) and isinstance(err, ValueError)
    with pytest.raises(I24Error, match="already registered"):
        COSTS.register("l2", center_x_cost)


def test_registered_solver_and_decorator() -> None:
    calls: list[int] = []

    @SOLVERS.register("counting_greedy")
    def counting(i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int, n_cols: int
                 ) -> tuple[np.ndarray, np.ndarray]:
        calls.append(len(i))
        return SOLVERS.get("greedy")(i, j, cost, n_rows, n_cols)

    try:
        plain = make_tracker("kiou", min_length=1)
        counted = make_tracker("kiou", solver="counting_greedy", min_length=1)
        for k in range(4):
            a = plain.update(boxes(k * S, [11.0 * k, 200.0], [20.0, 32.0], [0.9, 0.9]))
            b = counted.update(boxes(k * S, [11.0 * k, 200.0], [20.0, 32.0], [0.9, 0.9]))
            assert a == b
        assert calls and "counting_greedy" in SOLVERS
    finally:
        SOLVERS.unregister("counting_greedy")
    assert "counting_greedy" not in SOLVERS.names()


def test_presets_name_their_policies() -> None:
    for name in TRACKER_NAMES:
        cfg = tracker_config(name)
        assert cfg.association in CASCADES and cfg.metric in COSTS and cfg.solver in SOLVERS
    assert tracker_config("oracle").association == "oracle"
    assert tracker_config("bytetrack_l2").association == "byte"
    assert tracker_config("iout").solver == "greedy"


def test_the_oracle_is_a_cascade_policy() -> None:
    truth = [TracksArray(stamp_ns=k * S, ids=[7, 9], x=[11.0 * k, 100.0], y=[20.0, 32.0],
                         length=[15, 15], width=[6, 6], height=[5, 5], speed=[110, 0],
                         direction=[1, 1], classes=[0, 0], confidences=[1, 1], status=[1, 1])
             for k in range(3)]
    config = tracker_config("oracle", min_length=1)
    plain = KalmanTracker(config, truth=truth)                  # no subclass needed
    assert isinstance(plain.cascade, OracleCascade)
    shim = make_tracker("oracle", truth=truth, min_length=1)
    assert type(shim) is KalmanTracker and shim.cascade.reuses_ids
    for k in range(3):
        step = boxes(k * S, [11.0 * k + 0.5, 100.5, 500.0], [20.0, 32.0, 20.0], [0.9] * 3)
        assert plain.update(step) == shim.update(step)
    assert plain.track_ids.tolist() == [7, 9] and plain.dropped == {"unmatched": 3}
    with pytest.raises(I24Error, match="needs the truth"):
        KalmanTracker(config)


def test_the_track_table_keeps_its_columns_in_step() -> None:
    trk = make_tracker("bytetrack_l2", ids=itertools.count(5), min_length=1)
    trk.update(boxes(0, [0.0, 100.0, 300.0], [20.0, 20.0, 32.0], [0.9] * 3))
    tab = trk.tracks
    assert len(tab) == 3 and tab.x.shape == (3, 6) and tab.xv.shape == (3, 2)
    kept = tab.select(np.array([True, False, True]))
    assert kept.ids.tolist() == [5, 7] and kept.x[:, 0].tolist() == [0.0, 300.0]
    both = kept.concat(tab.select(np.array([1])))
    assert both.ids.tolist() == [5, 7, 6] and both.var.shape == (3, 6)
    assert not np.shares_memory(both.x, tab.x)
    with pytest.raises(FieldError, match="TrackTable.cls"):
        TrackTable(*(getattr(tab, n) if n != "cls" else tab.cls.astype(np.int64)
                     for n in ("ids", "segment", "born", "last_seen", "last_step", "stamp",
                               "hits", "direction", "cls", "conf", "x", "var", "xv")))
    trk.update(boxes(S, [], [], []))          # every tentative track ends with its rows
    assert len(trk.tracks) == 0 and len(trk.tracks.x) == 0 and len(TrackTable.empty()) == 0


def test_class_sizes_are_injected() -> None:
    assert class_size_table(dict(MEAN_SIZE_FT)) == KalmanParams().class_sizes
    assert KalmanParams().with_class_sizes(None) == KalmanParams()

    def first_length(**kw: object) -> float:
        trk = make_tracker("sort", min_length=1, **kw)  # type: ignore[arg-type]
        trk.update(boxes(0, [0.0], [20.0], [0.9], length=20.0))
        return float(trk.tracks.x[0, 2])

    default = first_length()
    assert first_length(class_sizes=dict(MEAN_SIZE_FT)) == default   # today's table
    longer = first_length(class_sizes={VehicleClass.SEDAN: (30.0, 6.0, 5.0)})
    assert longer > default
    with pytest.raises(ValueError, match="unknown class id"):
        class_size_table({42: (1.0, 1.0, 1.0)})

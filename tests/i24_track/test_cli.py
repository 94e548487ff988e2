"""i24-track, i24-eval and i24-bench-trackers on the default scenario."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.bag import BagWriter
from i24_msgs_py.topics import GPS_TOPIC, TRACKS_TOPIC
from i24_track.eval_inputs import detections_time_range, load_tracks, load_truth
from i24_track.evaluate import trajectory_errors
from i24_track.protocol import GpsProtocol, score_gps

from .conftest import ScenarioRun

BIN = Path(sys.executable).parent


def _run(*args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=600)


def test_track_then_eval(default_run: ScenarioRun, tmp_path: Path) -> None:
    out = tmp_path / "tracks"
    result = _run(BIN / "i24-track", default_run.bag, "--tracker", "sort", "--out", out)
    assert result.returncode == 0, result.stderr
    assert "sort:" in result.stdout and (out / "metadata.yaml").is_file()
    result = _run(BIN / "i24-eval", out, "--truth", default_run.bag, "--json",
                  tmp_path / "s.json", "--plots", tmp_path / "plots", "--why")
    assert result.returncode == 0, result.stderr
    scores = json.loads((tmp_path / "s.json").read_text())
    assert abs(scores["hota"] - 0.5187) < 0.02  # the pinned SORT score, through the CLIs
    assert scores["x_error_ft"] < 5.0
    for name in ("time_space.png", "errors.png", "why.png"):
        assert (tmp_path / "plots" / name).stat().st_size > 20_000
    why = scores["why"]                         # every switch the evaluator counted, explained
    assert sum(why["switches"].values()) == scores["idsw"] > 0
    assert why["switches"]["hand_off"] > 0 and "hand_off" in result.stdout
    assert all(side.endswith(("_EB", "_WB")) for side in why["hand_off_switches_by_side"])
    gps = _run(BIN / "i24-eval", out, "--gps", default_run.bag, "--why")
    assert gps.returncode == 2 and "--why needs --truth" in gps.stderr


def test_bench_table(default_run: ScenarioRun, tmp_path: Path) -> None:
    result = _run(BIN / "i24-bench-trackers", default_run.bag, "--out", tmp_path,
                  "--trackers", "iout", "oracle")
    assert result.returncode == 0, result.stderr
    table = (tmp_path / "trackers.md").read_text().splitlines()
    assert table[0].startswith("| tracker | HOTA") and len(table) == 4


def test_eval_errors_are_one_line(default_run: ScenarioRun, tmp_path: Path) -> None:
    result = _run(BIN / "i24-eval", default_run.bag, "--truth", default_run.bag)
    assert result.returncode == 2 and "no tracks on /i24/tracks" in result.stderr
    result = _run(BIN / "i24-track", tmp_path / "none", "--out", tmp_path / "x")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    result = _run(BIN / "i24-track", default_run.bag, "--out", tmp_path / "y", "--step-s", "5")
    assert result.returncode == 2 and "--step-s must be in [0, 1]" in result.stderr


def _sort_tracks(default_run: ScenarioRun, out: Path) -> Path:
    if not out.exists():
        result = _run(BIN / "i24-track", default_run.bag, "--tracker", "sort", "--out", out,
                      "--quiet")
        assert result.returncode == 0, result.stderr
    return out


def _scores(tracks: Path, truth: Path, json_path: Path, *extra: object
            ) -> tuple[subprocess.CompletedProcess[str], dict[str, float]]:
    result = _run(BIN / "i24-eval", tracks, "--truth", truth, "--json", json_path, *extra)
    scores = json.loads(json_path.read_text()) if result.returncode == 0 else {}
    return result, scores


def test_a_tracks_bag_cut_at_half_is_refused_then_scores_lower(default_run: ScenarioRun,
                                                               tmp_path: Path) -> None:
    whole = _sort_tracks(default_run, tmp_path / "tracks")
    cut = tmp_path / "cut"
    shutil.copytree(whole, cut)
    mcap = next(cut.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    result, _ = _scores(cut, default_run.bag, tmp_path / "c.json")
    assert result.returncode == 2 and "file ends early" in result.stderr
    assert "--allow-truncated" in result.stderr and "Traceback" not in result.stderr
    result, cut_scores = _scores(cut, default_run.bag, tmp_path / "c.json", "--allow-truncated")
    assert result.returncode == 0, result.stderr
    assert "warning" in result.stderr and cut_scores["truncated"] is True
    _, full = _scores(whole, default_run.bag, tmp_path / "w.json")
    # the truth's range is the detections', not the tracks': the missing half is all misses
    assert full["steps"] == cut_scores["steps"] == len(default_run.truth)
    assert cut_scores["hota"] < full["hota"] - 0.1
    assert cut_scores["recall"] < 0.7 * full["recall"]
    assert full["idsw"] >= 0 and isinstance(full["idsw"], int)


def _write_tracks(path: Path, frames: list[TracksArray]) -> Path:
    with BagWriter(path) as writer:
        for f in frames:
            writer.write(TRACKS_TOPIC, f.stamp_ns, f)
    return path


def test_bad_track_states_are_refused_by_name(default_run: ScenarioRun,
                                              tmp_path: Path) -> None:
    truth = default_run.truth[:50]
    good = [TracksArray(**{**t.__dict__, "ids": t.ids + 1000}) for t in truth]
    nan_x = good[10].x.copy()
    nan_x[0] = np.nan
    frames = good[:10] + [TracksArray(**{**good[10].__dict__, "x": nan_x})] + good[11:]
    bag = _write_tracks(tmp_path / "nan", frames)
    result, _ = _scores(bag, default_run.bag, tmp_path / "n.json")
    assert result.returncode == 2 and "non-finite x" in result.stderr
    assert f"track {int(good[10].ids[0])}" in result.stderr
    result, scores = _scores(bag, default_run.bag, tmp_path / "n.json", "--drop-nonfinite")
    assert result.returncode == 0 and scores["dropped_nonfinite"] == 1
    assert "1 non-finite states dropped" in result.stdout
    text = (tmp_path / "n.json").read_text()
    assert "NaN" not in text and "Infinity" not in text      # strict JSON
    neg = good[5].width.copy()
    neg[-1] = -2.0
    bag = _write_tracks(tmp_path / "neg", good[:5] + [TracksArray(**{**good[5].__dict__,
                                                                      "width": neg})])
    result, _ = _scores(bag, default_run.bag, tmp_path / "g.json")
    assert result.returncode == 2 and "negative width" in result.stderr


def test_truth_of_another_scenario_is_refused_unless_forced(default_run: ScenarioRun,
                                                            tmp_path: Path) -> None:
    tracks = tmp_path / "tracks"
    shutil.copytree(_sort_tracks(default_run, tmp_path / "t0"), tracks)
    source = json.loads((tracks / "source.json").read_text())
    assert source["scenario"] == "default/seed 0" and source["tracker"] == "sort"
    (tracks / "source.json").write_text(json.dumps({**source, "scenario": "default/seed 3"}))
    result, _ = _scores(tracks, default_run.bag, tmp_path / "s.json")
    assert result.returncode == 2 and "another scenario" in result.stderr
    result, _ = _scores(tracks, default_run.bag, tmp_path / "s.json", "--force")
    assert result.returncode == 0, result.stderr


def test_gps_protocol_on_the_simulated_fleet(default_run: ScenarioRun, tmp_path: Path) -> None:
    tracks = _sort_tracks(default_run, tmp_path / "tracks")
    result = _run(BIN / "i24-eval", tracks, "--gps", default_run.bag, "--json",
                  tmp_path / "g.json")
    assert result.returncode == 0, result.stderr
    gps = json.loads((tmp_path / "g.json").read_text())
    assert gps["protocol"] == "gps" and gps["precision"] > 0.9      # unlabeled not counted
    assert 0.5 < gps["recall"] <= 1.0 and 0.0 < gps["recall_per_gt"] <= 1.0
    # streamed from the bags (issue #15): the scores of the in-memory protocol
    x_range = tuple(json.loads((default_run.bag / "manifest.json").read_text())["covered_x_ft"])
    want, gt, tr = score_gps(load_truth(default_run.bag, GPS_TOPIC), load_tracks(tracks).frames,
                             detections_time_range(default_run.bag), GpsProtocol(x_range=x_range))
    errors, _ = trajectory_errors(gt, tr, x_range)
    for name, value in {**want.__dict__, "x_error_ft": errors.x, "steps": len(gt)}.items():
        assert gps[name] == pytest.approx(value, abs=1e-9), name
    result = _run(BIN / "i24-eval", tracks, "--gps", tracks)
    assert result.returncode == 2 and "no GPS truth" in result.stderr

"""i24-track, i24-eval and i24-bench-trackers on the default scenario."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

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
                  tmp_path / "s.json", "--plots", tmp_path / "plots")
    assert result.returncode == 0, result.stderr
    scores = json.loads((tmp_path / "s.json").read_text())
    assert abs(scores["hota"] - 0.5116) < 0.02  # the pinned SORT score, through the CLIs
    assert scores["x_error_ft"] < 5.0
    for name in ("time_space.png", "errors.png"):
        assert (tmp_path / "plots" / name).stat().st_size > 20_000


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

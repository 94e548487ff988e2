"""``i24-calib reestimate`` and ``drift-report`` from the command line; their errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from i24_calib.reestimate.series import read_series, write_series
from i24_msgs_py.arrays import HomographySource
from i24_msgs_py.bag import BagWriter

from .conftest import DriftRun

BIN = Path(sys.executable).parent


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / "i24-calib"), *args], capture_output=True, text=True,
                          timeout=300)


def test_reestimate_then_drift_report(drift_run: DriftRun, tmp_path: Path) -> None:
    out = tmp_path / "dynamic"
    stats = tmp_path / "stats.json"
    r = _run("reestimate", str(drift_run.bag), "--method", "dynamic", "--out", str(out),
             "--side", "P02C01_EB", "--stats", str(stats), "--quiet")
    assert r.returncode == 0, r.stderr
    side_stats = json.loads(stats.read_text())["P02C01_EB"]
    n = side_stats["instants"]
    assert n == side_stats["backgrounds"] >= 5  # 150 s, a background every 30 s
    recs = read_series(out)
    assert f"{len(recs)} records for 1 camera-sides from {n} of {n} instants" in r.stdout
    assert len(recs) >= 15 and {x.source for x in recs} == {HomographySource.DYNAMIC}
    report = tmp_path / "report"
    r = _run("drift-report", str(drift_run.bag), "--series", f"dynamic={out}", "--out",
             str(report))
    assert r.returncode == 0, r.stderr
    summary = json.loads((report / "summary.json").read_text())
    side = summary["dynamic"]["per_side_ft"]["P02C01_EB"]
    assert side < 0.6 * summary["reference"]["per_side_ft"]["P02C01_EB"]
    assert (report / "drift_over_time.png").stat().st_size > 10_000
    assert (report / "drift_per_side.png").stat().st_size > 5_000


def test_series_bag_round_trip(drift_run: DriftRun, tmp_path: Path) -> None:
    recs = drift_run.series["online"]
    assert write_series(tmp_path / "s", recs) == len(recs)
    back = read_series(tmp_path / "s")
    key = lambda r: (r.camera_id, int(r.direction), r.valid_from_ns)  # noqa: E731
    assert sorted(map(key, back)) == sorted(map(key, recs))


@pytest.mark.parametrize(("args", "message"), [
    (["reestimate", "{bag}", "--method", "static", "--out", "{exists}"], "exists already"),
    (["reestimate", "{empty}", "--method", "static", "--out", "{new}", "--calibration",
      "{cal}"], "no sensor_msgs/msg/CompressedImage camera topics"),
    (["reestimate", "{bag}", "--method", "static", "--out", "{new}", "--side", "P09C09_EB"],
     "P09C09_EB is not in the calibration"),
    (["drift-report", "{empty}", "--out", "{new}", "--calibration", "{cal}"], "truth.npz"),
    (["drift-report", "{bag}", "--series", "nonsense", "--out", "{new}"], "NAME=BAG"),
])
def test_errors_are_one_line(drift_run: DriftRun, tmp_path: Path, args: list[str],
                             message: str) -> None:
    exists = tmp_path / "exists"
    exists.mkdir()
    empty = tmp_path / "empty"
    with BagWriter(empty):
        pass
    fmt = {"bag": drift_run.bag, "exists": exists, "empty": empty, "new": tmp_path / "new",
           "cal": drift_run.bag / "calibration"}
    r = _run(*[a.format(**fmt) for a in args])
    assert r.returncode == 2, r.stdout + r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr

"""i24-calib fit / report / convert from the command line."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from i24_calib.calibration import Calibration

BIN = Path(sys.executable).parent / "i24-calib"


def _run(*args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.data
def test_report_lists_every_side(i24_data: Path, tmp_path: Path) -> None:
    result = _run("report", i24_data / "calibration_P01_P40", "--csv", tmp_path / "r.csv",
                  "--plot", tmp_path / "r.png")
    assert result.returncode == 0, result.stderr
    assert "490 camera-sides; mean state plane error over sides with points: 0.4590 ft" \
        in result.stdout
    with (tmp_path / "r.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 490
    assert (tmp_path / "r.png").stat().st_size > 10_000


@pytest.mark.data
def test_fit_writes_a_better_calibration(i24_data: Path, tmp_path: Path) -> None:
    result = _run("fit", i24_data / "calibration_P01_P40", "--out", tmp_path / "fit")
    assert result.returncode == 0, result.stderr
    summary = result.stdout.strip().splitlines()[-1]
    new, stored = (float(summary.split(k)[1].split()[0]) for k in ("new ", "stored "))
    assert new <= stored
    assert len(Calibration.load(tmp_path / "fit").sides) == 490


def test_convert_points_and_boxes(circle_calibration: Calibration, tmp_path: Path) -> None:
    circle_calibration.save(tmp_path / "cal")
    pts = tmp_path / "pts.csv"
    pts.write_text("x,y\n2000,30\n2100,-40\nnan,1\n")
    out = tmp_path / "state.csv"
    assert _run("convert", tmp_path / "cal", pts, out, "--from", "roadway", "--to",
                "state").returncode == 0
    back = tmp_path / "road.csv"
    result = _run("convert", tmp_path / "cal", out, back, "--from", "state", "--to", "roadway")
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(back.open()))
    assert float(rows[0]["x"]) == pytest.approx(2000, abs=0.01)
    assert float(rows[1]["y"]) == pytest.approx(-40, abs=0.01)
    assert rows[2]["reason"] == "1"
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("x,y,length,width,height,direction\n2250,30,15,6,5,1\n")
    img = tmp_path / "img.csv"
    assert _run("convert", tmp_path / "cal", boxes, img, "--from", "roadway", "--to", "image",
                "--side", "P01C01_EB", "--boxes").returncode == 0
    road = tmp_path / "road_boxes.csv"
    assert _run("convert", tmp_path / "cal", img, road, "--from", "image", "--to", "roadway",
                "--side", "P01C01_EB", "--boxes").returncode == 0
    row = next(csv.DictReader(road.open()))
    np.testing.assert_allclose([float(row[k]) for k in ("x", "y", "length", "width", "height")],
                               [2250, 30, 15, 6, 5], atol=0.01)


@pytest.mark.parametrize(("args", "message"), [
    (["report", "/no/such"], "no such calibration folder"),
    (["convert", "{cal}", "/no/file.csv", "{tmp}/o.csv", "--from", "state", "--to",
      "roadway"], "/no/file.csv: no such file"),
    (["convert", "{cal}", "{bad}", "{tmp}/o.csv", "--from", "state", "--to", "roadway"],
     "missing column(s) y"),
    (["convert", "{cal}", "{bad}", "{tmp}/o.csv", "--from", "image", "--to", "state"],
     "--side NAME"),
])
def test_bad_input_is_one_line(circle_calibration: Calibration, tmp_path: Path,
                               args: list[str], message: str) -> None:
    circle_calibration.save(tmp_path / "cal")
    bad = tmp_path / "bad.csv"
    bad.write_text("x,z\n1,2\n")
    result = _run(*[a.format(cal=tmp_path / "cal", tmp=tmp_path, bad=bad) for a in args])
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr

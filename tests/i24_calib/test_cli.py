"""i24-calib fit / report / convert from the command line."""

from __future__ import annotations

import csv
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_calib.cli import CORNER_COLUMNS
from i24_calib.homography import project_to_image
from i24_calib.refit import GROSS_FIT_ERROR_FT, refit_calibration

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


# -- gross fits, strict side names, short rows ----------------------------------------------
GROSS_NOISE_FT = 15.0


def _with_correspondences(cal: Calibration, tmp_path: Path) -> Path:
    """``cal`` with exact correspondences on P01C01_EB and ones 15 ft off on P01C01_WB."""
    rng = np.random.default_rng(0)
    sides = {}
    for name, side in cal.sides.items():
        x = np.repeat(np.arange(2150.0, 2360.0, 15.0), 3)
        y = side.direction * np.tile([18.0, 30.0, 45.0], len(x) // 3)
        state, _ = cal.roadway.roadway_to_state(x, y)
        image = project_to_image(side.p, np.column_stack([state, np.zeros(len(state))]))
        if side.direction < 0:
            state = state + rng.normal(0.0, GROSS_NOISE_FT, state.shape)
        sides[name] = replace(side, image_pts=image, state_pts=state)
    Calibration(cal.roadway, sides).save(tmp_path / "cal")
    return tmp_path / "cal"


def test_gross_fit_errors_are_invalid(circle_calibration: Calibration, tmp_path: Path) -> None:
    cal = _with_correspondences(circle_calibration, tmp_path)
    report = _run("report", cal, "--csv", tmp_path / "r.csv")
    assert report.returncode == 0, report.stderr
    rows = {r["side"]: r for r in csv.DictReader((tmp_path / "r.csv").open())}
    assert rows["P01C01_EB"]["valid"] == "True" and rows["P01C01_EB"]["status"] == "ok"
    assert rows["P01C01_WB"]["valid"] == "False"
    assert rows["P01C01_WB"]["status"] == "gross fit error"
    assert float(rows["P01C01_WB"]["mean_ft"]) > GROSS_FIT_ERROR_FT
    assert "invalid for a gross fit error (mean > 5 ft) (1): P01C01_WB" in report.stdout
    assert "sides without a valid homography (1): P01C01_WB" in report.stdout
    fit = _run("fit", cal, "--out", tmp_path / "fit")
    assert fit.returncode == 0, fit.stderr
    assert "INVALID: gross fit error" in fit.stdout
    assert "written undefined) (1): P01C01_WB" in fit.stdout
    new = Calibration.load(tmp_path / "fit")
    assert new.sides["P01C01_EB"].valid and not new.sides["P01C01_WB"].valid


def test_refit_marks_gross_sides(circle_calibration: Calibration, tmp_path: Path) -> None:
    cal = Calibration.load(_with_correspondences(circle_calibration, tmp_path))
    new, fits = refit_calibration(cal)
    by_name = {f.side.name: f for f in fits}
    assert not by_name["P01C01_EB"].gross and by_name["P01C01_EB"].mean_ft < 1e-3
    assert by_name["P01C01_WB"].gross and by_name["P01C01_WB"].mean_ft > GROSS_FIT_ERROR_FT
    assert not new.sides["P01C01_WB"].valid


def test_box_class_column_and_height_fallback(circle_calibration: Calibration,
                                              tmp_path: Path) -> None:
    circle_calibration.save(tmp_path / "cal")
    corners, _ = circle_calibration.roadway_to_image(
        "P01C01", 1, *(np.array([v]) for v in (2250.0, 30.0, 20.0, 6.0, 5.0, 1)))
    corners[:, 4:] = 2 * corners[:, :4] - corners[:, 4:]          # tops below the bottoms
    boxes = tmp_path / "boxes.csv"
    boxes.write_text(",".join([*CORNER_COLUMNS, "class"]) + "\n"
                     + ",".join(map(str, corners.ravel())) + ",0\n")
    out = tmp_path / "road.csv"
    result = _run("convert", tmp_path / "cal", boxes, out, "--from", "image", "--to",
                  "roadway", "--side", "P01C01_EB", "--boxes")
    assert result.returncode == 0, result.stderr
    assert "height from the class (fitted height <= 0): 1" in result.stdout
    row = next(csv.DictReader(out.open()))
    assert row["reason"] == "0" and float(row["height"]) == pytest.approx(5.640231)


@pytest.mark.parametrize(("text", "args", "message"), [
    ("x,y\n1,2\n3\n", ["--from", "state", "--to", "roadway"],
     "pts.csv line 3: 1 field(s), the header has 2"),
    ("x,y\n1,2\n\n3,4,5\n", ["--from", "state", "--to", "roadway"],
     "pts.csv line 4: 3 field(s), the header has 2"),
    ("x,y\n1,abc\n", ["--from", "state", "--to", "roadway"],
     "pts.csv line 2: column y: not a number ('abc')"),
    ("x,y\n1,2\n", ["--from", "image", "--to", "state", "--side", "P01C01_eb"],
     "--side: camera-side 'P01C01_eb' is not of the form PxxCxx_EB or PxxCxx_WB"),
])
def test_bad_rows_and_sides_name_the_file_and_line(circle_calibration: Calibration,
                                                   tmp_path: Path, text: str,
                                                   args: list[str], message: str) -> None:
    circle_calibration.save(tmp_path / "cal")
    pts = tmp_path / "pts.csv"
    pts.write_text(text)
    result = _run("convert", tmp_path / "cal", pts, tmp_path / "o.csv", *args)
    assert result.returncode == 2, result.stdout
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_bad_extents_line_through_the_cli(tmp_path: Path) -> None:
    from .test_calibration_io import i24_layout

    folder = i24_layout(tmp_path / "i24", {}, "P01C01_EB=1,2,3,4\nP01C02_WB=5,6\n")
    result = _run("report", folder)
    assert result.returncode == 2
    assert f"{folder / 'camera_extents.config'} line 2: expected NAME=xmin,xmax,ymin,ymax" \
        in result.stderr and "Traceback" not in result.stderr

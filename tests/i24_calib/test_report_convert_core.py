"""The ROS-free cores of ``i24-calib report`` / ``fit`` / ``convert`` (i24_calib.fit_quality,
i24_calib.csv_convert), called directly."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from i24_calib import csv_convert, fit_quality
from i24_calib.calibration import Calibration
from i24_calib.refit import refit_calibration
from i24_msgs_py.errors import ConfigError, FieldError

from .test_cli import _with_correspondences


def test_side_rows_and_table_lines(circle_calibration: Calibration, tmp_path: Path) -> None:
    cal = Calibration.load(_with_correspondences(circle_calibration, tmp_path))
    rows = fit_quality.side_rows(cal)
    by = {r["side"]: r for r in rows}
    assert [r["side"] for r in rows] == sorted(cal.sides)
    assert by["P01C01_EB"]["status"] == fit_quality.STATUS_OK
    assert by["P01C01_WB"]["status"] == fit_quality.STATUS_GROSS
    assert by["P01C01_WB"]["valid"] is False
    lines = fit_quality.table_lines(rows)
    assert lines[0].startswith("side") and lines[0].endswith("status")
    assert "sides without a valid homography (1): P01C01_WB" in lines
    assert fit_quality.conditioning_lines(cal)[0].startswith("median spline: ")
    fit_quality.write_rows_csv(rows, tmp_path / "r.csv")
    assert len(list(csv.DictReader((tmp_path / "r.csv").open()))) == len(rows)
    _, fits = refit_calibration(cal)
    fit_lines = fit_quality.fit_lines(fits, tmp_path / "fit")
    assert fit_lines[-1].startswith(f"mean over {len(fits)} sides: new ")
    assert any("INVALID: gross fit error" in line for line in fit_lines)


def test_convert_points_round_trip(circle_calibration: Calibration, tmp_path: Path) -> None:
    pts = tmp_path / "pts.csv"
    pts.write_text("x,y\n2000,30\n2100,-40\n")
    lines = csv_convert.convert_points(circle_calibration, "roadway", "state", pts,
                                       tmp_path / "s.csv")
    assert len(lines) == 1 and lines[0].startswith("converted 2 points roadway -> state: ")
    csv_convert.convert_points(circle_calibration, "state", "roadway", tmp_path / "s.csv",
                               tmp_path / "r.csv")
    back = np.array([[float(r["x"]), float(r["y"])]
                     for r in csv.DictReader((tmp_path / "r.csv").open())])
    np.testing.assert_allclose(back, [[2000, 30], [2100, -40]], atol=0.01)


def test_convert_refuses_bad_input(circle_calibration: Calibration, tmp_path: Path) -> None:
    pts = tmp_path / "pts.csv"
    pts.write_text("x,z\n1,2\n")
    with pytest.raises(FieldError, match=r"pts.csv: missing column\(s\) y"):
        csv_convert.read_columns(pts, ["x", "y"])
    with pytest.raises(ConfigError, match="--side NAME"):
        csv_convert.convert_points(circle_calibration, "image", "state", pts, tmp_path / "o")
    with pytest.raises(ConfigError, match="--boxes converts image <-> roadway only"):
        csv_convert.convert_boxes(circle_calibration, "state", "roadway", pts, tmp_path / "o",
                                  "P01C01_EB")
    with pytest.raises(FieldError, match=r"nowhere.csv: no such file"):
        csv_convert.read_columns(tmp_path / "nowhere.csv", ["x"])

"""The project's own calibration format round-trips; bad folders give clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from i24_calib.calibration import Calibration, load_class_sizes
from i24_msgs_py.classes import MEAN_SIZE_FT, VehicleClass
from i24_msgs_py.errors import I24Error


def test_own_format_round_trip(circle_calibration: Calibration, tmp_path: Path) -> None:
    circle_calibration.save(tmp_path / "cal")
    back = Calibration.load(tmp_path / "cal")
    assert sorted(back.sides) == sorted(circle_calibration.sides)
    for name, side in circle_calibration.sides.items():
        np.testing.assert_array_equal(back.sides[name].h, side.h)
        np.testing.assert_array_equal(back.sides[name].p, side.p)
    pts = circle_calibration.roadway.curve.points[::50] + 10.0
    a = circle_calibration.roadway.state_to_roadway(pts)
    b = back.roadway.state_to_roadway(pts)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
    assert not any(p.suffix == ".pkl" for p in (tmp_path / "cal").iterdir())


def test_nan_homography_survives_saving(circle_calibration: Calibration, tmp_path: Path) -> None:
    from i24_calib.calibration import CameraSide

    nan_side = CameraSide("P09C09", -1, np.full((3, 3), np.nan), np.full((3, 4), np.nan))
    cal = Calibration(circle_calibration.roadway, {nan_side.name: nan_side})
    cal.save(tmp_path / "c")
    assert not Calibration.load(tmp_path / "c").sides["P09C09_WB"].valid


def test_missing_and_wrong_folders(tmp_path: Path) -> None:
    with pytest.raises(I24Error, match="no such calibration folder"):
        Calibration.load(tmp_path / "none")
    with pytest.raises(I24Error, match="not a calibration folder"):
        Calibration.load(tmp_path)
    (tmp_path / "correspondences.json").write_text("{broken")
    with pytest.raises(I24Error, match=r"correspondences.json: not valid JSON"):
        Calibration.load(tmp_path)


def test_class_sizes_from_the_fitted_parameters(i24_data: Path) -> None:
    sizes = load_class_sizes(i24_data / "kalman_filter_params" / "kf_params_save4.json")
    assert sizes[VehicleClass.SEDAN] == pytest.approx((14.988, 5.763, 5.640), abs=1e-3)
    assert len(sizes) == 8
    for cls, size in MEAN_SIZE_FT.items():  # the embedded copy of the class table
        assert sizes[cls] == pytest.approx(size, abs=1e-5)

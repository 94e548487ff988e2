"""The project's own calibration format round-trips; bad folders give clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from i24_calib.calibration import Calibration, load_class_sizes, parse_side_name
from i24_msgs_py.classes import MEAN_SIZE_FT, VehicleClass
from i24_msgs_py.errors import CalibrationError, I24Error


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


# -- strict camera-side names and extents lines ---------------------------------------------
def i24_layout(folder: Path, sides: dict[str, object], extents: str | None = None) -> Path:
    """A minimal I-24 MOTION layout: a straight 1,000 ft median, ``sides``, extents text."""
    folder.mkdir(parents=True, exist_ok=True)
    x0, y0 = 1.77e6, 6.2e5
    tck = {"t": [0.0] * 4 + [1000.0] * 4, "k": 3,
           "c": [[x0 + 1000.0 * k / 3 for k in range(4)], [y0] * 4]}
    (folder / "splines.json").write_text(json.dumps({"median_tck": tck}))
    (folder / "correspondences.json").write_text(json.dumps(sides))
    if extents is not None:
        (folder / "camera_extents.config").write_text(extents)
    return folder


@pytest.mark.parametrize("name", ["P08C01_eb", "P08C01", "P08C01_EBX", "_EB", "P8C1_WB"])
def test_side_names_are_parsed_strictly(tmp_path: Path, name: str) -> None:
    folder = i24_layout(tmp_path, {name: {}})
    with pytest.raises(I24Error, match=rf"correspondences.json: camera-side '{name}' is not of "
                                       "the form PxxCxx_EB or PxxCxx_WB"):
        Calibration.load(folder)
    with pytest.raises(I24Error, match=rf"--side: camera-side '{name}'"):
        parse_side_name(name, "--side")
    assert parse_side_name("P08C01_WB", "x") == ("P08C01", -1)


@pytest.mark.parametrize(("text", "message"), [
    ("P01C01_EB=1,2,3,4\nP01C02_EB=1,2,3\n", r"camera_extents.config line 2: expected "
                                             r"NAME=xmin,xmax,ymin,ymax, got 'P01C02_EB=1,2,3'"),
    ("# comment\n\nP01C01_eb=1,2,3,4\n", r"camera_extents.config line 3: camera-side "
                                          r"'P01C01_eb'"),
    ("P01C01_EB=1,2,x,4\n", r"camera_extents.config line 1: not a number"),
    ("P01C01_EB 1,2,3,4\n", r"camera_extents.config line 1: expected NAME="),
])
def test_bad_extents_lines_name_the_line(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(I24Error, match=message):
        Calibration.load(i24_layout(tmp_path, {}, text))


def test_own_format_side_keys_must_match(circle_calibration: Calibration, tmp_path: Path) -> None:
    circle_calibration.save(tmp_path / "cal")
    path = tmp_path / "cal" / "calibration.json"
    doc = json.loads(path.read_text())
    sides = doc["sides"]
    doc["sides"] = {"P01C01_EB": sides["P01C01_WB"]}
    path.write_text(json.dumps(doc))
    with pytest.raises(I24Error, match=r"calibration.json: sides.P01C01_EB: camera_id 'P01C01' "
                                       r"and direction -1 do not match its name"):
        Calibration.load(tmp_path / "cal")
    doc["sides"] = {"p01c01_wb": sides["P01C01_WB"]}
    path.write_text(json.dumps(doc))
    with pytest.raises(I24Error, match=r"calibration.json: camera-side 'p01c01_wb'"):
        Calibration.load(tmp_path / "cal")
    del sides["P01C01_WB"]["h"]
    doc["sides"] = {"P01C01_WB": sides["P01C01_WB"]}
    path.write_text(json.dumps(doc))
    with pytest.raises(I24Error, match=r"calibration.json: sides.P01C01_WB.h: missing$"):
        Calibration.load(tmp_path / "cal")


# -- every loader failure names the file and the key ----------------------------------------
def _corrupt(doc: dict, change: str) -> object:
    """``doc`` (a saved calibration.json) changed as ``change`` says."""
    side = doc["sides"]["P01C01_EB"]
    if change == "h-shape":
        side["h"] = side["h"][:2]
    elif change == "p-text":
        side["p"] = "identity"
    elif change == "no-eb-side":
        del doc["eb_side"]
    elif change == "eb-side-text":
        doc["eb_side"] = "east"
    elif change == "eb-side-zero":
        doc["eb_side"] = 0
    elif change == "points":
        side["image_pts"] = [[1, 2, 3]]
    elif change == "class":
        doc["class_sizes"] = {"spaceship": [1, 2, 3]}
    elif change == "class-size":
        doc["class_sizes"] = {"sedan": [1, 2]}
    elif change == "sides-list":
        doc["sides"] = []
    elif change == "list":
        return [doc]
    return doc


@pytest.mark.parametrize(("change", "message"), [
    ("h-shape", r"calibration.json: sides.P01C01_EB.h: expected 3x3, got 2x3$"),
    ("p-text", r"calibration.json: sides.P01C01_EB.p: expected 3x4 numbers"),
    ("no-eb-side", r"calibration.json: eb_side: missing$"),
    ("eb-side-text", r"calibration.json: eb_side: expected a number, got 'east'$"),
    ("eb-side-zero", r"calibration.json: eb_side: RoadwaySystem: eb_side must be \+1 or -1"),
    ("points", r"calibration.json: sides.P01C01_EB.image_pts: expected Nx2, got 1x3$"),
    ("class", r"calibration.json: class_sizes.spaceship: unknown vehicle class 'spaceship'"),
    ("class-size", r"calibration.json: class_sizes.sedan: expected \[length, width, height\]"),
    ("sides-list", r"calibration.json: sides: expected an object, got list$"),
    ("list", r"calibration.json: must be a JSON object, got list$"),
])
def test_a_bad_calibration_json_names_the_file_and_key(
        circle_calibration: Calibration, tmp_path: Path, change: str, message: str) -> None:
    circle_calibration.save(tmp_path / "cal")
    path = tmp_path / "cal" / "calibration.json"
    path.write_text(json.dumps(_corrupt(json.loads(path.read_text()), change)))
    with pytest.raises(CalibrationError, match=message) as info:
        Calibration.load(tmp_path / "cal")
    assert isinstance(info.value, ValueError) and str(path) in str(info.value)


def test_a_truncated_calibration_json_or_roadway_names_the_file(
        circle_calibration: Calibration, tmp_path: Path) -> None:
    circle_calibration.save(tmp_path / "cal")
    path = tmp_path / "cal" / "calibration.json"
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    with pytest.raises(CalibrationError, match=rf"{path}: not valid JSON"):
        Calibration.load(tmp_path / "cal")
    path.write_text(text)
    npz = tmp_path / "cal" / "roadway.npz"
    npz.write_bytes(npz.read_bytes()[:100])
    with pytest.raises(CalibrationError, match=rf"{npz}: not a valid roadway file"):
        Calibration.load(tmp_path / "cal")
    np.savez(npz, points=np.zeros((3, 2)))
    with pytest.raises(CalibrationError, match=rf"{npz}: tangents, ds, u0: missing"):
        Calibration.load(tmp_path / "cal")


@pytest.mark.parametrize(("entry", "message"), [
    ({}, r"correspondences.json: P01C01_EB.H: missing$"),
    ({"H": [[1, 0, 0], [0, 1, 0]]}, r"correspondences.json: P01C01_EB.H: expected 3x3, got 2x3"),
    ({"H": np.eye(3).tolist(), "P": [[1, 2], [3]]},
     r"correspondences.json: P01C01_EB.P: expected 3x4 numbers, got ragged rows"),
    ({"H": np.eye(3).tolist(), "P": np.ones((3, 4)).tolist(), "corr_pts_px": [1, 2, 3],
      "space_pts_ft": []}, r"correspondences.json: P01C01_EB.corr_pts_px: expected Nx2, got 3"),
])
def test_a_bad_i24_side_names_the_file_and_key(tmp_path: Path, entry: dict,
                                               message: str) -> None:
    with pytest.raises(CalibrationError, match=message):
        Calibration.load(i24_layout(tmp_path, {"P01C01_EB": entry}))


def test_a_bad_spline_names_the_file_and_key(tmp_path: Path) -> None:
    folder = i24_layout(tmp_path, {})
    (folder / "splines.json").write_text(json.dumps({"median_tck": {"t": [0, 1], "k": 3}}))
    with pytest.raises(CalibrationError, match=r"splines.json: median_tck.c: missing$"):
        Calibration.load(folder)
    (folder / "splines.json").write_text(json.dumps({"spline": {}}))
    with pytest.raises(CalibrationError, match=r"splines.json: median_tck: missing$"):
        Calibration.load(folder)


def test_a_bad_class_size_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "kf.json"
    path.write_text('{"class_size": ')
    with pytest.raises(CalibrationError, match=rf"{path}: not valid JSON"):
        load_class_sizes(path)
    path.write_text('{"q": 1}')
    with pytest.raises(CalibrationError, match=rf"{path}: class_size: missing$"):
        load_class_sizes(path)

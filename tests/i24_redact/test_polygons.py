"""The redactions file: round trip, time ranges at their ends, errors naming the entry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from i24_msgs_py.errors import ConfigError
from i24_redact.polygons import (
    CameraRedactions,
    RedactionPlan,
    TimedPolygon,
    read_redactions,
    write_redactions,
)

SQUARE = [[10, 10], [50, 10], [50, 40], [10, 40]]
ORIGIN = 1_700_000_000_000_000_000


def _file(tmp_path: Path, **doc: object) -> Path:
    path = tmp_path / "redactions.json"
    path.write_text(json.dumps({"format": "i24-redactions", "version": 1, **doc}))
    return path


def test_round_trip(tmp_path: Path) -> None:
    plan = RedactionPlan({"P03C01": CameraRedactions(
        (np.array(SQUARE, float),), (TimedPolygon(np.array(SQUARE, float), 1.5, 9.0, "fill"),),
        (1920, 1080), ORIGIN)})
    write_redactions(plan, tmp_path / "r.json")
    back = read_redactions(tmp_path / "r.json").for_camera("P03C01")
    assert back.image_size == (1920, 1080) and back.time_origin_ns == ORIGIN
    np.testing.assert_array_equal(back.masks[0], SQUARE)
    (p,) = back.polygons
    assert (p.start_s, p.end_s, p.mode) == (1.5, 9.0, "fill")
    np.testing.assert_array_equal(p.points, SQUARE)


def test_a_polygon_applies_within_its_span_both_ends_included(tmp_path: Path) -> None:
    plan = read_redactions(_file(tmp_path, time_origin_ns=ORIGIN, cameras={"P09C04": [
        {"points": SQUARE, "start_s": 12.0, "end_s": 40.5}]}))
    cam = plan.for_camera("P09C04")
    ns = 1_000_000_000
    at = {t: len(cam.active(ORIGIN + int(t * ns))) for t in (11.999, 12.0, 20.0, 40.5, 40.501)}
    assert at == {11.999: 0, 12.0: 1, 20.0: 1, 40.5: 1, 40.501: 0}
    assert cam.active(ORIGIN + 12 * ns - 1) == ()             # one nanosecond early
    assert cam.polygons[0].mode == "blur"                      # the seed's default
    assert plan.for_camera("P01C01").polygons == ()            # a camera it does not name


def test_the_i24v_importers_file_reads(tmp_path: Path) -> None:
    """``i24-i24v import`` writes this shape from final_redactions.cpkl."""
    path = _file(tmp_path, pixels="1080p", cameras={"P09C04": [
        {"points": SQUARE, "start_s": 0.0, "end_s": 3600.0}]})
    cam = read_redactions(path).for_camera("P09C04")
    assert cam.image_size == (1920, 1080)
    np.testing.assert_allclose(cam.scale_to(960, 540), [0.5, 0.5])


@pytest.mark.parametrize(("doc", "message"), [
    ({"cameras": {"P09C04": [{"points": SQUARE[:2], "start_s": 0, "end_s": 1}]}},
     r"cameras\.P09C04\[0\]\.points: a polygon needs >= 3 points, got 2"),
    ({"cameras": {"P09C04": [{"points": SQUARE, "start_s": 5, "end_s": 1}]}},
     r"cameras\.P09C04\[0\]: end_s \(1\.0 s\) is before start_s \(5\.0 s\)"),
    ({"cameras": {"P09C04": [{"points": SQUARE, "start_s": 0, "end_s": 1, "mode": "pixelate"}]}},
     r"cameras\.P09C04\[0\]: mode 'pixelate' is not one of blur, fill"),
    ({"cameras": {"P09C04": [{"points": SQUARE, "end_s": 1}]}},
     r"cameras\.P09C04\[0\]: missing 'start_s'"),
    ({"masks": {"camera9": [SQUARE]}}, r"masks\.camera9: 'camera9' is not a camera name"),
    ({"masks": {"P01C01": [[[0, 0], [1, "x"], [2, 2]]]}},
     r"masks\.P01C01\[0\]: expected a list of \[x, y\] points"),
    ({"pixels": "8k"}, r"pixels: unknown '8k'"),
    ({"time_origin_ns": -1}, r"time_origin_ns: expected integer ns >= 0"),
])
def test_bad_entries_are_named(tmp_path: Path, doc: dict, message: str) -> None:
    path = _file(tmp_path, **doc)
    with pytest.raises(ConfigError, match=rf"redactions\.json: {message}"):
        read_redactions(path)


def test_an_unknown_camera_and_a_wrong_file(tmp_path: Path) -> None:
    path = _file(tmp_path, masks={"P07C02": [SQUARE]})
    with pytest.raises(ConfigError, match=r"cameras\.P07C02: unknown camera 'P07C02' \(not "
                                          r"among the 2 cameras known\)"):
        read_redactions(path, cameras=["P01C01", "P01C02"])
    (tmp_path / "x.json").write_text('{"format": "something else"}')
    with pytest.raises(ConfigError, match=r"x\.json: not a redactions file"):
        read_redactions(tmp_path / "x.json")
    (tmp_path / "y.json").write_text("{")
    with pytest.raises(ConfigError, match=r"y\.json: not JSON"):
        read_redactions(tmp_path / "y.json")

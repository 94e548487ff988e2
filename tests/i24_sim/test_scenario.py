"""Scenario files: defaults, and clear errors naming the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from i24_sim.scenario import ScenarioError, load_scenario

REPO = Path(__file__).resolve().parents[2]


def test_default_file_matches_the_built_in_default() -> None:
    from_file = load_scenario(REPO / "scenarios" / "default.yaml")
    assert from_file == load_scenario()
    road = from_file.road
    assert from_file.n_frames == 600 and road.poles * road.cameras_per_pole == 12


@pytest.mark.parametrize(("text", "message"), [
    ("duration_s: -1", "duration_s: must be > 0"),
    ("bogus: 1", "bogus: unknown key"),
    ("road: {poles: 2.5}", "road.poles: expected int"),
    ("road: {wheels: 4}", "road.wheels: unknown key"),
    ("traffic: {demand_veh_h: lots}", "traffic.demand_veh_h: expected float"),
    ("detections: {miss_rate: 1.5}", "detections.miss_rate: must be in [0, 1]"),
    ("fps: 7", "fps: must be one of"),
    ("road: {source: calibration}", "road.calibration and road.cameras are needed"),
    ("[1, 2", "not valid YAML"),
])
def test_invalid_scenarios_name_the_key(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")) \
            as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "none.yaml")


def test_camera_not_in_calibration(i24_data: Path, tmp_path: Path) -> None:
    from i24_sim.geometry import calibration_site

    cfg = load_scenario(road={"source": "calibration",
                              "calibration": str(i24_data / "calibration_P01_P40"),
                              "cameras": ["P10C01", "P99C09"]}).road
    with pytest.raises(ScenarioError, match="road.cameras: P99C09 is not in the calibration"):
        calibration_site(cfg)


def test_real_calibration_site(i24_data: Path) -> None:
    from i24_sim.geometry import calibration_site

    cfg = load_scenario(road={"source": "calibration",
                              "calibration": str(i24_data / "calibration_P01_P40"),
                              "cameras": ["P10C01", "P10C02"]}).road
    site = calibration_site(cfg)
    assert site.camera_ids == ["P10C01", "P10C02"]
    assert all(c.extent for c in site.cameras)  # the real cameras see the real road


def test_missing_sumo_gives_an_install_hint(monkeypatch: pytest.MonkeyPatch,
                                            tmp_path: Path) -> None:
    import sys

    from i24_sim import traffic

    monkeypatch.setattr(sys, "executable", str(tmp_path / "python"))
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ScenarioError, match="SUMO is not installed: run `make setup`"):
        traffic.sumo_binary()


def test_every_n_frames_must_be_positive() -> None:
    from i24_sim.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match="render.every_n_frames"):
        load_scenario(render={"every_n_frames": 0})

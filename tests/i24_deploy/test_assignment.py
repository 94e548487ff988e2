"""A deployment of the whole instrument from its real host assignment list."""

from __future__ import annotations

from pathlib import Path

import pytest

from i24_calib.calibration import Calibration
from i24_deploy.assignment import deployment_document, read_assignment
from i24_deploy.cli import main
from i24_deploy.deployment import load_deployment, parse_deployment
from i24_deploy.plan import host_plan
from i24_msgs_py.errors import ConfigError


@pytest.fixture(scope="module")
def calibration_dir(i24_data: Path) -> Path:
    return i24_data / "calibration_P01_P40"


@pytest.fixture(scope="module")
def calibration(calibration_dir: Path) -> Calibration:
    return Calibration.load(calibration_dir)


def test_the_real_list_has_294_cameras_on_9_hosts(calibration_dir: Path) -> None:
    a = read_assignment(calibration_dir / "cam_assignment_294cams.list")
    assert len(a.cameras) == 294
    assert a.host_names() == [f"videonode{k}" for k in range(1, 10)]
    assert set(a.priorities) == {1, 2, 3}


def test_the_instrument_plan_covers_every_host_and_reports_the_uncalibrated(
        calibration_dir: Path, calibration: Calibration) -> None:
    a = read_assignment(calibration_dir / "cam_assignment_294cams.list")
    doc, left_out = deployment_document(a, calibration, str(calibration_dir), segments=2)
    dep = parse_deployment(doc, "instrument")
    valid = {s.camera_id for s in calibration.sides.values() if s.valid}
    assert set(left_out) == set(a.cameras) - valid and len(left_out) == 49
    assert {"P01C03", "P47C01", "P38C12"} <= set(left_out)
    assert len(dep.cameras) == 245 and len(dep.hosts) == 9
    assert [s.name for s in dep.shards] == ["eb0", "eb1", "wb0", "wb1"]
    seam = dep.shards[0].x_max_ft
    assert dep.shards[2].x_max_ft == seam and 5_000 < seam < 20_000
    assert [h.name for h in dep.hosts if h.merger] == ["videonode9"]
    for host in dep.hosts:
        plan = host_plan(dep, host.name)
        detectors = [n for n in plan.nodes if n.executable == "i24-detector"]
        assert len(detectors) == len(host.cameras)
    assert sum(len(h.shards) for h in dep.hosts) == 4


def test_i24_deploy_writes_the_instrument_deployment(
        calibration_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "instrument.yaml"
    assert main(["--from-assignment", str(calibration_dir / "cam_assignment_294cams.list"),
                 "--calibration", str(calibration_dir), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "294 cameras on 9 hosts" in text and "(left out, 49): P01C03 P02C03" in text
    assert "9 hosts, 245 cameras, 4 tracker shard(s)" in text
    assert sum(line.startswith("videonode") for line in text.splitlines()) == 9
    assert len(load_deployment(out).cameras) == 245


@pytest.mark.parametrize(("text", "message"), [
    ("name|host\nP01C01|a\n", "line 1: expected the header"),
    ("name=str|host=str|priority=int\nP01C01|a\n", "line 2: expected name|host|priority"),
    ("name=str|host=str|priority=int\nP01C01|a|1\nP01C01|b|2\n", "listed twice: P01C01"),
])
def test_a_bad_assignment_list_is_refused_naming_the_line(tmp_path: Path, text: str,
                                                          message: str) -> None:
    path = tmp_path / "cams.list"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        read_assignment(path)

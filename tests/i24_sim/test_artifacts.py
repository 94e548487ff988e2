"""The App. 8 artifacts and illumination changes as scenario options; generation on the real
I-24 calibration."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from i24_calib.calibration import Calibration
from i24_msgs_py.bag import BagReader
from i24_sim.generate import generate
from i24_sim.scenario import ScenarioError, load_scenario

from .conftest import SMALL

WHOLE_IMAGE = [[0, 0], [960, 0], [960, 540], [0, 540]]


def test_artifacts(tmp_path: Path) -> None:
    scenario = load_scenario(**{**SMALL, "duration_s": 1.0}, render={"illumination": 0.3},
                             artifacts={"missing_poles": [2], "undefined_sides": ["P01C01_EB"],
                                        "masked_regions": {"P01C02": WHOLE_IMAGE},
                                        "privacy_masks": {"P01C01": [[0, 0], [200, 0],
                                                                     [200, 100], [0, 100]]}})
    run = generate(scenario, 3, tmp_path / "bag", progress=False)
    assert run.cameras == 2                                   # pole 2 is missing
    cal = Calibration.load(tmp_path / "bag" / "calibration")
    assert not cal.side("P01C01", 1).valid and cal.side("P01C01", -1).valid
    homographies = {(h.camera_id, int(h.direction)): h
                    for _, h in BagReader(tmp_path / "bag").arrays(["/i24/homography"])}
    assert not homographies[("P01C01", 1)].valid
    reader = BagReader(tmp_path / "bag")
    blind = [b for _, b in reader.arrays(["/i24/P01C02/boxes_image"])]
    truth = [b for _, b in reader.arrays(["/i24/P01C02/truth/boxes_image"])]
    assert sum(len(b) for b in blind) == 0 and sum(len(b) for b in truth) > 0
    frames = [cv2.imdecode(np.asarray(m.data), cv2.IMREAD_COLOR)
              for _, m in reader.read(["/i24/P01C01/image/compressed"])]
    assert frames[0][:100, :200].max() < 40                   # blacked out (JPEG ringing)
    means = [f[300:, :].mean() for f in frames]
    assert max(means) - min(means) > 2.0                      # the light changes


@pytest.mark.parametrize(("artifacts", "message"), [
    ({"undefined_sides": ["P01C01"]}, "artifacts.undefined_sides"),
    ({"masked_regions": {"P01C01": [[0, 0], [1, 1]]}}, "artifacts.masked_regions.P01C01"),
    ({"missing_poles": ["two"]}, "artifacts.missing_poles"),
])
def test_bad_artifacts_name_the_key(artifacts: dict, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        load_scenario(artifacts=artifacts)


def test_unknown_camera_in_a_mask(tmp_path: Path) -> None:
    scenario = load_scenario(**SMALL, artifacts={"privacy_masks": {"P09C09": WHOLE_IMAGE}})
    with pytest.raises(ScenarioError, match="artifacts.privacy_masks.P09C09: no such camera"):
        generate(scenario, 0, tmp_path / "bag", progress=False)


def test_generation_on_the_real_calibration(i24_data: Path, tmp_path: Path) -> None:
    scenario = load_scenario(
        duration_s=1.0, render={"enabled": False},
        road={"source": "calibration", "calibration": str(i24_data / "calibration_P01_P40"),
              "cameras": ["P10C02", "P10C03"]},
        traffic={"warmup_s": 200.0, "bottleneck_x_ft": 9000.0, "demand_veh_h": 4000.0})
    run = generate(scenario, 1, tmp_path / "bag", progress=False)
    assert run.cameras == 2 and run.truth_boxes > 0 and run.detections > 0
    cal = Calibration.load(tmp_path / "bag" / "calibration")
    assert {s.camera_id for s in cal.sides.values()} == {"P10C02", "P10C03"}

"""A short drift scenario (scenarios/drift.yaml cut to 150 s), generated once per session,
its backgrounds, and every method's series."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from i24_calib.calibration import Calibration
from i24_calib.reestimate.background import Background, backgrounds_from_bag
from i24_calib.reestimate.pipeline import METHODS, ReestimationConfig, reestimate
from i24_msgs_py.arrays import HomographyRecord
from i24_sim.generate import generate
from i24_sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[3]


@dataclass(frozen=True)
class DriftRun:
    bag: Path
    calibration: Calibration
    backgrounds: dict[str, list[Background]]
    series: dict[str, list[HomographyRecord]]


@pytest.fixture(scope="session")
def drift_run(tmp_path_factory: pytest.TempPathFactory) -> DriftRun:
    data = yaml.safe_load((REPO / "scenarios" / "drift.yaml").read_text())
    data["duration_s"] = 150.0
    data["traffic"]["warmup_s"] = 60.0
    bag = tmp_path_factory.mktemp("drift") / "bag"
    generate(load_scenario(None, **data), 0, bag, progress=False)
    cal = Calibration.load(bag / "calibration")
    config = ReestimationConfig()
    series, _ = reestimate(bag, cal, METHODS, config, progress=False)
    return DriftRun(bag, cal, backgrounds_from_bag(bag, None, config.background, False), series)

"""The default scenario (seed 0, frames not rendered), generated once, projected once."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pytest

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray
from i24_msgs_py.bag import BagReader
from i24_sim.generate import TRUTH_TOPIC, generate
from i24_sim.scenario import load_scenario
from i24_track.batch import roadway_steps

REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class ScenarioRun:
    bag: Path
    frames: list[RoadwayBoxesArray]
    truth: list[TracksArray]
    covered: tuple[float, float]


@pytest.fixture(scope="session")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> ScenarioRun:
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", render={"enabled": False})
    bag = tmp_path_factory.mktemp("default") / "bag"
    generate(scenario, 0, bag, progress=False)
    cal = Calibration.load(bag / "calibration")
    truth = [t for _, t in BagReader(bag).arrays([TRUTH_TOPIC])]
    covered = tuple(json.loads((bag / "manifest.json").read_text())["covered_x_ft"])
    return ScenarioRun(bag, roadway_steps(bag, cal), truth, covered)  # type: ignore[arg-type]

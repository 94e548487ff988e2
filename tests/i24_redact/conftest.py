"""A short piece of scenarios/privacy.yaml (1080p frames, readable plates), made once."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from i24_sim.generate import generate
from i24_sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def privacy_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """2 s, 2 poles x 1 camera, seed 0."""
    data = yaml.safe_load((REPO / "scenarios" / "privacy.yaml").read_text())
    data["duration_s"] = 2.0
    data["road"]["cameras_per_pole"] = 1
    bag = tmp_path_factory.mktemp("privacy") / "bag"
    generate(load_scenario(**data), 0, bag, progress=False)
    return bag

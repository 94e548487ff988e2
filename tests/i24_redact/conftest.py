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
    """2 s, 2 poles x 1 camera (P01C01, P02C01), seed 0."""
    return _generate(tmp_path_factory, "privacy", "", cameras_per_pole=1)


@pytest.fixture(scope="session")
def house_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """2 s, 1 pole x 2 cameras, seed 0: P01C02 sees the house and the walkers."""
    return _generate(tmp_path_factory, "house", "P01C02", poles=1, cameras_per_pole=2)


def _generate(tmp_path_factory: pytest.TempPathFactory, name: str, house: str,
              **road: int) -> Path:
    data = yaml.safe_load((REPO / "scenarios" / "privacy.yaml").read_text())
    data["duration_s"] = 2.0
    data["road"].update(road)
    data["render"]["house_camera"] = house
    bag = tmp_path_factory.mktemp(name) / "bag"
    generate(load_scenario(**data), 0, bag, progress=False)
    return bag

"""Two seconds of the default scenario with frames (seed 0: held out, the shipped model was
trained on seed 1), generated once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from i24_sim.generate import generate
from i24_sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def frames_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("frames") / "bag"
    generate(load_scenario(REPO / "scenarios" / "default.yaml", duration_s=2.0), 0, bag,
             progress=False)
    return bag

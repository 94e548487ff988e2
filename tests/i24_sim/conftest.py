"""A small scenario generated once per test session (2 poles, 4 s, frames rendered)."""

from __future__ import annotations

import pytest

from i24_sim.generate import GenerationResult, generate
from i24_sim.scenario import Scenario, load_scenario

SMALL = {"duration_s": 4.0, "road": {"poles": 2, "cameras_per_pole": 2, "length_ft": 4000.0},
         "traffic": {"warmup_s": 60.0, "bottleneck_x_ft": 2600.0, "bottleneck_start_s": -50.0,
                     "bottleneck_duration_s": 60.0}}


@pytest.fixture(scope="session")
def small_scenario() -> Scenario:
    return load_scenario(**SMALL)


@pytest.fixture(scope="session")
def small_run(small_scenario: Scenario, tmp_path_factory: pytest.TempPathFactory
              ) -> GenerationResult:
    return generate(small_scenario, 5, tmp_path_factory.mktemp("sim") / "small", progress=False)

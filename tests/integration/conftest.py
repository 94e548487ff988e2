"""Fixtures of the integration tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from i24_sim.generate import generate
from i24_sim.scenario import load_scenario
from i24_track.cli import main_track

from .browser import headless_chromium


@pytest.fixture
def browser(tmp_path: Path) -> Iterator[Any]:
    """Headless Chromium driven by Selenium (skips without it)."""
    yield from headless_chromium(tmp_path / "profile")


@pytest.fixture(scope="session")
def rendered_scenario(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A 4 s scenario with frames (one pole, two cameras) and its offline tracks."""
    root = tmp_path_factory.mktemp("rendered")
    generate(load_scenario(duration_s=4.0, road={"poles": 1, "cameras_per_pole": 2,
                                                 "length_ft": 3000.0},
                           traffic={"warmup_s": 40.0, "bottleneck_x_ft": 2000.0,
                                    "bottleneck_start_s": -30.0,
                                    "bottleneck_duration_s": 30.0}), 4, root / "bag",
             progress=False)
    assert main_track([str(root / "bag"), "--tracker", "bytetrack_l2", "--out",
                       str(root / "tracks"), "--quiet"]) == 0
    return root / "bag", root / "tracks"

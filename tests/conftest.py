"""Shared fixtures: ROS environment per test graph, the real I-24 data folder."""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import pytest

from i24_calib.calibration import Calibration
from i24_calib.roadway import RoadwaySystem
from i24_msgs_py.env import configure_ros_environment

from .geometry_fixtures import make_circle_calibration, make_circle_system

configure_ros_environment()

REPO = Path(__file__).resolve().parents[1]
DATA_DIR = Path(os.environ.get("I24_DATA_DIR", REPO.parent / "shared" / "data"))
# Each test graph gets its own domain; the base moves with the pid so parallel runs differ.
_DOMAINS = itertools.count(20 + (os.getpid() % 8) * 10)


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> int:
    """A fresh ``ROS_DOMAIN_ID`` (set in this process's environment, inherited by children)."""
    domain = next(_DOMAINS) % 100 + 1
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE",
                       os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"))
    return domain


def require_data(sub: str) -> Path:
    """The folder ``../shared/data/<sub>``; skip without it, fail if ``I24_REQUIRE_DATA=1``."""
    path = DATA_DIR / sub
    if not path.is_dir():
        reason = f"reference data {path} is absent"
        if os.environ.get("I24_REQUIRE_DATA") == "1":
            pytest.fail(f"{reason} and I24_REQUIRE_DATA=1")
        pytest.skip(reason)
    return path


@pytest.fixture(scope="session")
def i24_data() -> Path:
    """``../shared/data/i24`` (see :func:`require_data`)."""
    return require_data("i24")


@pytest.fixture(scope="session")
def mot_reference() -> Path:
    """``../shared/data/mot_reference`` (see :func:`require_data`)."""
    return require_data("mot_reference")


@pytest.fixture(scope="session")
def circle_system() -> RoadwaySystem:
    """A 4,000 ft arc of radius 3,000 ft with a yellow-line table (exact answers)."""
    return make_circle_system()


@pytest.fixture(scope="session")
def circle_calibration(circle_system: RoadwaySystem) -> Calibration:
    """One pole, an EB and a WB camera with a consistent H and P over the arc."""
    return make_circle_calibration(circle_system)

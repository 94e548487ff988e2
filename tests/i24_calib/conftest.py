"""Fixtures of the i24_calib tests: the real I-24 calibration, loaded once."""

from __future__ import annotations

from pathlib import Path

import pytest

from i24_calib.calibration import Calibration


@pytest.fixture(scope="session")
def real_calibration(i24_data: Path) -> Calibration:
    return Calibration.load(i24_data / "calibration_P01_P40")

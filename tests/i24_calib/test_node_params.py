"""``i24_calib.server_params`` and ``estimator_params``: the calibration nodes' parameters,
files and schemas from one declaration each."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from i24_calib.estimator_params import EstimatorSettings
from i24_calib.estimator_params import parameter_schema as estimator_schema
from i24_calib.reestimate.pipeline import ReestimationConfig
from i24_calib.server_params import ServerSettings
from i24_calib.server_params import parameter_schema as server_schema
from i24_msgs_py.errors import ConfigError, I24Error
from i24_msgs_py.settings import bind

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "i24_calib"


def _params(node: str) -> dict:
    doc = yaml.safe_load((PACKAGE / "config" / f"{node}.param.yaml").read_text())
    return doc[node]["ros__parameters"]


def _schema(node: str) -> dict:
    schema = json.loads((PACKAGE / "schema" / f"{node}.schema.json").read_text())
    return schema["properties"][node]["properties"]["ros__parameters"]["properties"]


def test_the_written_files_are_current() -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "write_schemas.py"),
                           "--check", "i24_calib"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_parameter_files_bind_to_the_defaults() -> None:
    assert bind(ServerSettings, _params("homography_server")) == ServerSettings()
    assert bind(EstimatorSettings, _params("homography_estimator")) == EstimatorSettings()


def test_the_schemas_name_every_parameter_with_its_rule() -> None:
    assert json.loads((PACKAGE / "schema" / "homography_server.schema.json").read_text()) \
        == server_schema()
    assert json.loads((PACKAGE / "schema" / "homography_estimator.schema.json").read_text()) \
        == estimator_schema()
    assert set(_schema("homography_server")) == {"calibration", "series"}
    props = _schema("homography_estimator")
    assert props["min_support"] == {
        "type": "integer", "default": 4, "description": "instants a smoothing window must hold",
        "minimum": 1, "maximum": 1000}
    assert props["overlap"]["maximum"] == 0.95 and props["window_s"]["default"] == 20.0


def test_estimator_settings_map_onto_the_reestimation_config() -> None:
    assert EstimatorSettings().reestimation_config() == ReestimationConfig()
    config = EstimatorSettings(window_s=30.0, smoothing_window_s=90.0,
                               degree=0).reestimation_config()
    assert config.online_background.window_s == 30.0
    assert (config.smoothing.window_s, config.smoothing.degree) == (90.0, 0)
    with pytest.raises(ConfigError, match=r"degree: must be in \[0, 1\], got 2"):
        EstimatorSettings(degree=2)
    with pytest.raises(I24Error, match="max_window_s"):        # wider than the widest
        EstimatorSettings(smoothing_window_s=1000.0).reestimation_config()

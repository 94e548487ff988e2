"""``i24_detect.detector_params``: the detector node's parameters, file and schema from one
declaration."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from i24_detect.detector_params import DetectorSettings, ModelSettings, parameter_schema
from i24_detect.model_runner import DEFAULT_CHECKPOINT
from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import bind

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "i24_detect"


def test_the_written_files_are_current() -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "write_schemas.py"),
                           "--check", "i24_detect"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_parameter_file_binds_to_the_defaults() -> None:
    doc = yaml.safe_load((PACKAGE / "config" / "detector.param.yaml").read_text())
    params = doc["detector"]["ros__parameters"]
    assert "checkpoint" not in params                  # a path on this machine
    common = {k: v for k, v in params.items() if k in DetectorSettings.__dataclass_fields__}
    model = {k: v for k, v in params.items() if k not in common}
    assert bind(DetectorSettings, common) == DetectorSettings()
    assert bind(ModelSettings, model) == ModelSettings()
    assert ModelSettings().checkpoint == str(DEFAULT_CHECKPOINT)


def test_the_schema_names_every_parameter_with_its_rule() -> None:
    schema = json.loads((PACKAGE / "schema" / "detector.schema.json").read_text())
    assert schema == parameter_schema()
    props = schema["properties"]["detector"]["properties"]["ros__parameters"]["properties"]
    assert props["mode"]["enum"] == ["replay", "model"]
    assert props["batch"] == {"type": "integer", "default": 1,
                              "description": "model: frames per forward pass",
                              "minimum": 1, "maximum": 64}
    assert "default" not in props["checkpoint"]


def test_settings_refuse_by_name() -> None:
    with pytest.raises(ConfigError, match=r"mode: must be one of replay, model, got 'train'"):
        DetectorSettings(mode="train")
    with pytest.raises(ConfigError, match=r"score_threshold: must be in \[0, 1\], got 1.5"):
        ModelSettings(score_threshold=1.5)

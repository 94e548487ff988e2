"""``i24_track.projector_params``: the roadway projector's parameters, file and schema from
one declaration."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import bind
from i24_track.projector_params import ProjectorSettings, parameter_schema

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "i24_track"


def test_the_written_files_are_current() -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "write_schemas.py"),
                           "--check", "i24_track"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_parameter_file_binds_to_the_defaults() -> None:
    doc = yaml.safe_load((PACKAGE / "config" / "roadway_projector.param.yaml").read_text())
    params = doc["roadway_projector"]["ros__parameters"]
    assert params["cameras"] == [""]                   # ROS cannot read an empty array
    assert bind(ProjectorSettings, params) == ProjectorSettings()


def test_the_schema_names_every_parameter_with_its_rule() -> None:
    schema = json.loads((PACKAGE / "schema" / "roadway_projector.schema.json").read_text())
    assert schema == parameter_schema()
    node = schema["properties"]["roadway_projector"]["properties"]["ros__parameters"]
    props = node["properties"]
    assert set(props) == {"calibration", "cameras", "batch_period_s", "batch_max_messages",
                          "multi_camera_topics"}
    assert props["batch_period_s"] == {
        "type": "number", "default": 0.02,
        "description": "longest wait of a message for its batch (s)",
        "minimum": 0.001, "maximum": 1.0}
    assert props["cameras"]["type"] == "array"


def test_settings_refuse_by_name_and_drop_empty_camera_ids() -> None:
    with pytest.raises(ConfigError, match=r"batch_max_messages: must be in \[1, 100000\]"):
        ProjectorSettings(batch_max_messages=0)
    assert ProjectorSettings(cameras=("", "P01C01")).cameras == ("P01C01",)

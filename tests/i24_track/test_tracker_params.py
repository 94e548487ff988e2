"""``i24_track.tracker_params``: the tracker node's parameters, file and schema from one
declaration."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import bind
from i24_track.tracker_params import TrackerNodeSettings, parameter_schema

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "i24_track"


def test_the_written_files_are_current() -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "write_schemas.py"),
                           "--check"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_parameter_file_binds_to_the_defaults() -> None:
    doc = yaml.safe_load((PACKAGE / "config" / "tracker.param.yaml").read_text())
    assert bind(TrackerNodeSettings, doc["tracker"]["ros__parameters"]) == \
        TrackerNodeSettings()


def test_the_schema_names_every_parameter_with_its_rule() -> None:
    schema = json.loads((PACKAGE / "schema" / "tracker.schema.json").read_text())
    assert schema == parameter_schema()
    node = schema["properties"]["tracker"]["properties"]["ros__parameters"]["properties"]
    assert node["latency_window_s"] == {
        "type": "number", "default": 0.5, "description": "longest wait for a late camera (s)",
        "minimum": 0, "maximum": 10}
    assert "oracle" not in node["tracker"]["enum"]
    config = node["config"]["properties"]
    assert config["min_hits"]["minimum"] == 1 and "default" not in config["min_hits"]
    assert config["max_age_s"]["exclusiveMinimum"] == 0
    assert config["motion"]["enum"] == ["kalman", "none"]
    assert set(config) >= {"association", "metric", "solver", "nms_iou", "overlap_match"}


def test_node_settings_refuse_by_name() -> None:
    with pytest.raises(ConfigError, match=r"latency_window_s: must be in \[0, 10\], got 11"):
        TrackerNodeSettings(latency_window_s=11.0)
    with pytest.raises(ConfigError, match=r"tracker: must be one of sort, .*got 'oracle'"):
        TrackerNodeSettings(tracker="oracle")

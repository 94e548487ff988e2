"""``i24_i24v.video_source_params``: the video source's parameters, file and schema from one
declaration."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from i24_i24v.video import DEFAULT_JPEG_QUALITY
from i24_i24v.video_source_params import VideoSourceSettings, parameter_schema
from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import bind

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "i24_i24v"


def test_the_written_files_are_current() -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "write_schemas.py"),
                           "--check", "i24_i24v"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_parameter_file_binds_to_the_defaults() -> None:
    doc = yaml.safe_load((PACKAGE / "config" / "video_source.param.yaml").read_text())
    assert bind(VideoSourceSettings, doc["video_source"]["ros__parameters"]) == \
        VideoSourceSettings()


def test_the_schema_names_every_parameter_with_its_rule() -> None:
    schema = json.loads((PACKAGE / "schema" / "video_source.schema.json").read_text())
    assert schema == parameter_schema()
    props = schema["properties"]["video_source"]["properties"]["ros__parameters"]["properties"]
    assert props["jpeg_quality"] == {
        "type": "integer", "default": DEFAULT_JPEG_QUALITY,
        "description": "JPEG quality of the published images", "minimum": 1, "maximum": 100}
    assert props["rate"]["minimum"] == 0.0 and props["rate"]["maximum"] == 1000.0


def test_settings_refuse_by_name() -> None:
    with pytest.raises(ConfigError, match=r"rate: must be in \[0, 1000\], got -1"):
        VideoSourceSettings(rate=-1.0)

"""The parameters of ``i24-roadway-projector``, declared once (ROS-free).

From :class:`ProjectorSettings` come the node's ROS parameter descriptors
(:func:`i24_msgs_py.nodes.settings_params.declare_settings`), the parameter file
``config/roadway_projector.param.yaml`` and its JSON schema
``schema/roadway_projector.schema.json``, written by ``tools/write_schemas.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting

__all__ = ["NODE_NAME", "PROG", "ProjectorSettings", "parameter_file",
           "parameter_schema"]

NODE_NAME = "roadway_projector"
PROG = "i24-roadway-projector"


@dataclass(frozen=True)
class ProjectorSettings:
    """The node's parameters (``calibration`` is required; empty cameras = every one)."""

    calibration: str = setting("", doc="calibration folder (roadway system, fields of view)")
    cameras: tuple[str, ...] = setting((), doc="camera ids to subscribe")
    batch_period_s: float = setting(0.02, ge=0.001, le=1.0,
                                    doc="longest wait of a message for its batch (s)")
    batch_max_messages: int = setting(1000, ge=1, le=100_000,
                                      doc="a batch this large is projected at once")
    multi_camera_topics: tuple[str, ...] = setting(
        (), doc="ImageBoxesBatch topics of multi-camera detector processes, beside the "
        "per-camera topics")

    def __post_init__(self) -> None:
        check_settings(self)
        param_files.drop_empty_strings(self)


def parameter_file() -> dict[str, Any]:
    """``config/roadway_projector.param.yaml``'s content: the defaults."""
    return param_files.parameter_file(NODE_NAME, ProjectorSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file."""
    return param_files.parameter_schema(NODE_NAME, PROG, ProjectorSettings)

"""The parameters of ``i24-homography-server``, declared once (ROS-free).

From :class:`ServerSettings` come the node's ROS parameter descriptors
(:func:`i24_msgs_py.nodes.settings_params.declare_settings`), the parameter file
``config/homography_server.param.yaml`` and its JSON schema
``schema/homography_server.schema.json``, written by ``tools/write_schemas.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting

__all__ = ["NODE_NAME", "PROG", "ServerSettings", "parameter_file", "parameter_schema"]

NODE_NAME = "homography_server"
PROG = "i24-homography-server"


@dataclass(frozen=True)
class ServerSettings:
    """The node's parameters (``calibration`` is required)."""

    calibration: str = setting("", doc="reference calibration folder")
    series: tuple[str, ...] = setting((), doc="bags of Homography series (dynamic, static)")

    def __post_init__(self) -> None:
        check_settings(self)
        param_files.drop_empty_strings(self)


def parameter_file() -> dict[str, Any]:
    """``config/homography_server.param.yaml``'s content: the defaults."""
    return param_files.parameter_file(NODE_NAME, ServerSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file."""
    return param_files.parameter_schema(NODE_NAME, PROG, ServerSettings)

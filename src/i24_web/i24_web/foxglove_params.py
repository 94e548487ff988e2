"""The parameters of ``i24-foxglove``, declared once (ROS-free).

From :class:`FoxgloveSettings` come the node's ROS parameter descriptors,
``config/foxglove.param.yaml`` and ``schema/foxglove.schema.json`` (``tools/write_schemas.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting

__all__ = ["NODE_NAME", "FoxgloveSettings", "parameter_file", "parameter_schema"]

NODE_NAME = "foxglove"


@dataclass(frozen=True)
class FoxgloveSettings:
    """The node's parameters."""

    host: str = setting("127.0.0.1", doc="address of the Foxglove WebSocket server")
    port: int = setting(8765, ge=0, le=65535, doc="its TCP port (Foxglove's default)")
    cameras: tuple[str, ...] = setting((), doc="cameras whose images to serve (empty: none)")
    rate_hz: float = setting(10.0, gt=0.0, le=30.0, doc="most scene and image updates per "
                             "second per topic (the newest message is sent)")

    def __post_init__(self) -> None:
        check_settings(self)


def parameter_file() -> dict[str, Any]:
    """``config/foxglove.param.yaml``'s content: every parameter at its default."""
    return param_files.parameter_file(NODE_NAME, FoxgloveSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file (draft-07, Autoware's shape)."""
    return param_files.parameter_schema(NODE_NAME, "i24-foxglove", FoxgloveSettings)

"""The parameters of ``i24-web``, declared once (ROS-free).

From :class:`WebSettings` come the node's ROS parameter descriptors, ``config/web.param.yaml``
and ``schema/web.schema.json`` (``tools/write_schemas.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting

__all__ = ["NODE_NAME", "WebSettings", "parameter_file", "parameter_schema"]

NODE_NAME = "web"


@dataclass(frozen=True)
class WebSettings:
    """The node's parameters."""

    host: str = setting("127.0.0.1", doc="address to serve on (0.0.0.0: every interface; "
                        "the page has no login)")
    port: int = setting(8024, ge=0, le=65535, doc="TCP port of the page (0: a free one)")
    rate_hz: float = setting(10.0, gt=0.0, le=30.0, doc="page updates per second (bounded "
                             "whatever the graph's rate)")
    history_s: float = setting(120.0, gt=0.0, le=3600.0,
                               doc="time-space diagram: seconds of history")
    history_every_s: float = setting(0.5, gt=0.0, le=60.0,
                                     doc="time-space diagram: a point per track this often")
    camera: str = setting("", doc="the camera of the camera view: its frames, its "
                          "detector's boxes and the tracks projected back (empty: none)")
    calibration: str = setting("", doc="calibration folder for projecting the tracks into "
                               "the camera view (empty: its boxes only)")
    camera_rate_hz: float = setting(2.0, gt=0.0, le=10.0,
                                    doc="camera view updates per second (a JPEG each)")
    nice: int = setting(10, ge=0, le=19, doc="scheduling niceness of the server thread "
                        "(building and sending the page's updates), so the graph's nodes "
                        "come first; 0: the node's own")

    def __post_init__(self) -> None:
        check_settings(self)


def parameter_file() -> dict[str, Any]:
    """``config/web.param.yaml``'s content: every parameter at its default."""
    return param_files.parameter_file(NODE_NAME, WebSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file (draft-07, Autoware's shape)."""
    return param_files.parameter_schema(NODE_NAME, "i24-web", WebSettings)

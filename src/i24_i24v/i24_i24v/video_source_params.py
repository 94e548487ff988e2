"""The parameters of ``i24-video-source``, declared once (ROS-free).

From :class:`VideoSourceSettings` come the node's ROS parameter descriptors
(:func:`i24_msgs_py.nodes.settings_params.declare_settings`), the parameter file
``config/video_source.param.yaml`` and its JSON schema ``schema/video_source.schema.json``,
written by ``tools/write_schemas.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_i24v.video import DEFAULT_JPEG_QUALITY
from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting

__all__ = ["NODE_NAME", "PROG", "VideoSourceSettings", "parameter_file", "parameter_schema"]

NODE_NAME = "video_source"
PROG = "i24-video-source"


@dataclass(frozen=True)
class VideoSourceSettings:
    """The node's parameters (``video_dir`` is required; empty cameras = every file's)."""

    video_dir: str = setting("", doc="the release's video/ folder "
                             "(PXXCXX_<offset ns>.mkv files)")
    cameras: tuple[str, ...] = setting((), doc="camera ids to play (default: every file's)")
    rate: float = setting(1.0, ge=0.0, le=1000.0, doc="playback speed: 1 = the container's "
                          "timing, 0 = as fast as possible")
    jpeg_quality: int = setting(DEFAULT_JPEG_QUALITY, ge=1, le=100,
                                doc="JPEG quality of the published images")
    wait_for_subscribers_s: float = setting(0.0, ge=0.0, le=3600.0, doc="before the first "
                                            "frame, wait up to this long (s) until every "
                                            "topic has a subscriber")
    redactions: str = setting("", doc="redactions file whose virtual masks are filled black "
                              "in every frame before it is published (seed App. 8)")
    best_effort: bool = setting(False, doc="publish best effort (QoS sensor: reliable "
                                "subscribers receive nothing); default reliable")

    def __post_init__(self) -> None:
        check_settings(self)
        param_files.drop_empty_strings(self)


def parameter_file() -> dict[str, Any]:
    """``config/video_source.param.yaml``'s content: the defaults."""
    return param_files.parameter_file(NODE_NAME, VideoSourceSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file."""
    return param_files.parameter_schema(NODE_NAME, PROG, VideoSourceSettings)

"""The parameters of ``i24-redactor``, declared once (ROS-free).

From :class:`RedactorSettings` come the node's ROS parameter descriptors
(:func:`i24_msgs_py.nodes.settings_params.declare_settings`), ``config/redactor.param.yaml``
and its JSON schema ``schema/redactor.schema.json`` (``tools/write_schemas.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting
from i24_redact.bridging import BridgeConfig
from i24_redact.plates import PlateConfig
from i24_redact.redactor import PLATE_FILLS, RedactorConfig

__all__ = ["NODE_NAME", "PROG", "RedactorSettings", "parameter_file", "parameter_schema"]

NODE_NAME = "redactor"
PROG = "i24-redactor"
_PLATE, _REDACT = PlateConfig(), RedactorConfig()


@dataclass(frozen=True)
class RedactorSettings:
    """The node's parameters (``cameras`` is required)."""

    cameras: tuple[str, ...] = setting((), doc="camera ids whose images to redact")
    redactions: str = setting("", doc="redactions file (JSON: virtual masks and time-ranged "
                              "polygons per camera); empty: plates only")
    plates: bool = setting(True, doc="black out the plates of each frame's boxes")
    margin_ft: float = setting(_PLATE.margin_ft, ge=0.0, le=5.0,
                               doc="grow each plate by this on every side (ft)")
    margin_px: float = setting(_PLATE.margin_px, ge=0.0, le=50.0, doc="then by this (px)")
    jpeg_quality: int = setting(_REDACT.jpeg_quality, ge=1, le=100,
                                doc="JPEG quality of the redacted images")
    plate_fill: str = setting(_REDACT.plate_fill, choices=PLATE_FILLS,
                              doc="cover plates black (the seed's) or with the colour "
                              "around them (surround)")
    bridge: bool = setting(True, doc="also cover vehicles the detector missed in a frame "
                           "but found in the frames before and after")
    lookahead_frames: int = setting(1, ge=1, le=8, doc="with bridge, an image waits for the "
                                    "boxes of this many later frames (its latency, in "
                                    "frames)")
    boxes_wait_s: float = setting(1.0, gt=0.0, le=60.0, doc="how long an image waits for "
                                  "the boxes of its stamp")
    publish_without_boxes: bool = setting(False, doc="after boxes_wait_s, publish an image "
                                          "with masks and polygons only (default: drop it, "
                                          "its plates were not found)")

    def __post_init__(self) -> None:
        check_settings(self)
        param_files.drop_empty_strings(self)

    def bridge_config(self) -> BridgeConfig | None:
        return BridgeConfig(lookahead_frames=self.lookahead_frames) if self.bridge else None

    def redactor_config(self) -> RedactorConfig:
        return RedactorConfig(plates=self.plates, jpeg_quality=self.jpeg_quality,
                              plate_fill=self.plate_fill,
                              plate=PlateConfig(margin_ft=self.margin_ft,
                                                margin_px=self.margin_px))


def parameter_file() -> dict[str, Any]:
    """``config/redactor.param.yaml``'s content: the defaults."""
    return param_files.parameter_file(NODE_NAME, RedactorSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file."""
    return param_files.parameter_schema(NODE_NAME, PROG, RedactorSettings)

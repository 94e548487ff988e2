"""The parameters of ``i24-detector``, declared once (ROS-free).

:class:`DetectorSettings` holds the parameters of both modes, :class:`ModelSettings` those
of ``mode: model``, which the node declares only in that mode (as it always did).  From
them come the node's ROS parameter descriptors
(:func:`i24_msgs_py.nodes.settings_params.declare_settings`), ``config/detector.param.yaml``
and ``schema/detector.schema.json`` (``tools/write_schemas.py``).  ``checkpoint``'s default
is a path on this machine (the model shipped in ``i24_detect/models``), so neither file
carries it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_detect.inference import DEFAULT_SCORE
from i24_detect.model_runner import DEFAULT_CHECKPOINT
from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting

__all__ = ["MODES", "NODE_NAME", "PROG", "DetectorSettings", "ModelSettings",
           "parameter_file", "parameter_schema"]

NODE_NAME = "detector"
PROG = "i24-detector"
MODES = ("replay", "model")
_MACHINE_DEFAULTS = ("checkpoint",)


@dataclass(frozen=True)
class DetectorSettings:
    """The parameters of both modes (``camera_id`` is required; ``detections_bag`` in
    replay mode)."""

    camera_id: str = setting("", doc="camera to detect in, e.g. P01C01")
    mode: str = setting("replay", choices=MODES,
                        doc="replay a detection set or run the model")
    detections_bag: str = setting("", doc="replay: bag holding the detections")
    detections_topic: str = setting("", doc="replay: topic in that bag "
                                    "(default /i24/<cam>/boxes_image)")

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class ModelSettings:
    """The parameters of ``mode: model``."""

    checkpoint: str = setting(str(DEFAULT_CHECKPOINT), doc="model: checkpoint (default: "
                              "the model shipped in i24_detect/models)")
    device: str = setting("cpu", doc="model: torch device (cpu, cuda, cuda:1)")
    score_threshold: float = setting(DEFAULT_SCORE, ge=0.0, le=1.0,
                                     doc="model: least confidence")
    batch: int = setting(1, ge=1, le=64, doc="model: frames per forward pass")
    mask: str = setting("", doc="model: PNG mask, white = keep (optional)")
    threads: int = setting(1, ge=1, le=64, doc="model: torch CPU threads")

    def __post_init__(self) -> None:
        check_settings(self)


def parameter_file() -> dict[str, Any]:
    """``config/detector.param.yaml``'s content: the defaults (but ``checkpoint``'s)."""
    return param_files.parameter_file(NODE_NAME, DetectorSettings(), ModelSettings(),
                                      omit=_MACHINE_DEFAULTS)


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file."""
    return param_files.parameter_schema(NODE_NAME, PROG, DetectorSettings, ModelSettings,
                                        no_default=_MACHINE_DEFAULTS)

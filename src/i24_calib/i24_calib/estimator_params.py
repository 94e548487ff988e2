"""The parameters of ``i24-homography-estimator``, declared once (ROS-free).

:class:`EstimatorSettings` holds every parameter, its defaults those of
:class:`~i24_calib.reestimate.pipeline.ReestimationConfig` (``online_background`` and
``smoothing``), its ranges the node's; :meth:`EstimatorSettings.reestimation_config` maps
them onto that config (``window_s``, ``overlap``, ``min_frames`` the background's;
``step_s``, ``smoothing_window_s``, ``min_support``, ``degree`` the smoothing's).  From it
come the node's ROS parameter descriptors, ``config/homography_estimator.param.yaml`` and
``schema/homography_estimator.schema.json`` (``tools/write_schemas.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_calib.reestimate.background import BackgroundConfig
from i24_calib.reestimate.pipeline import ReestimationConfig
from i24_calib.reestimate.smoothing import SmoothingConfig
from i24_msgs_py import param_files
from i24_msgs_py.settings import check_settings, setting

__all__ = ["NODE_NAME", "PROG", "EstimatorSettings", "parameter_file", "parameter_schema"]

NODE_NAME = "homography_estimator"
PROG = "i24-homography-estimator"
_D = ReestimationConfig()
_B, _S = _D.online_background, _D.smoothing


@dataclass(frozen=True)
class EstimatorSettings:
    """The node's parameters (``calibration`` is required; empty cameras = every one)."""

    calibration: str = setting("", doc="reference calibration with labeled points")
    cameras: tuple[str, ...] = setting((), doc="camera ids (default: every camera)")
    best_effort: bool = setting(False, doc="subscribe images best effort (for camera drivers "
                                "that publish so); default reliable")
    window_s: float = setting(_B.window_s, ge=0.5, le=3600.0, doc="background window (s)")
    overlap: float = setting(_B.overlap, ge=0.0, le=0.95, doc="background overlap")
    min_frames: int = setting(_B.min_frames, ge=1, le=100_000,
                              doc="frames a background needs")
    step_s: float = setting(_S.step_s, ge=0.1, le=3600.0,
                            doc="spacing of published records (s)")
    smoothing_window_s: float = setting(_S.window_s, ge=1.0, le=3600.0,
                                        doc="smallest smoothing half-width (s)")
    min_support: int = setting(_S.min_support, ge=1, le=1000,
                               doc="instants a smoothing window must hold")
    degree: int = setting(_S.degree, ge=0, le=1, doc="0 = Gaussian mean, 1 = local line")

    def __post_init__(self) -> None:
        check_settings(self)
        param_files.drop_empty_strings(self)

    def reestimation_config(self) -> ReestimationConfig:
        """The parameters over :class:`ReestimationConfig`'s defaults (an inconsistent
        combination raises the configs' I24Error)."""
        background = BackgroundConfig(window_s=self.window_s, overlap=self.overlap,
                                      min_frames=self.min_frames)
        smoothing = SmoothingConfig(step_s=self.step_s, window_s=self.smoothing_window_s,
                                    min_support=self.min_support, degree=self.degree)
        return ReestimationConfig(online_background=background, smoothing=smoothing)


def parameter_file() -> dict[str, Any]:
    """``config/homography_estimator.param.yaml``'s content: the defaults."""
    return param_files.parameter_file(NODE_NAME, EstimatorSettings())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file."""
    return param_files.parameter_schema(NODE_NAME, PROG, EstimatorSettings)

"""Executable name -> node class, for ``i24-launch --compose`` (imports on demand)."""

from __future__ import annotations

import importlib
from collections.abc import Callable

__all__ = ["NODE_CLASSES"]

_PATHS = {
    "i24-detector": "i24_detect.nodes.detector_node:DetectorNode",
    "i24-foxglove": "i24_web.nodes.foxglove_node:FoxgloveBridge",
    "i24-homography-estimator": "i24_calib.nodes.homography_estimator:HomographyEstimator",
    "i24-homography-server": "i24_calib.nodes.homography_server:HomographyServer",
    "i24-roadway-projector": "i24_track.nodes.roadway_projector:RoadwayProjector",
    "i24-track-merger": "i24_track.nodes.merger_node:TrackMergerNode",
    "i24-tracker": "i24_track.nodes.tracker_node:TrackerNode",
    "i24-web": "i24_web.nodes.web_node:WebNode",
}


def _loader(path: str) -> Callable[[], type]:
    def load() -> type:
        module, _, name = path.partition(":")
        return getattr(importlib.import_module(module), name)

    return load


#: executable -> a callable returning the node class
NODE_CLASSES: dict[str, Callable[[], type]] = {k: _loader(v) for k, v in _PATHS.items()}

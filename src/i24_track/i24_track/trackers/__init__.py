"""The benchmark's trackers in roadway coordinates (SORT, IOUT, KIOU, ByteTrack-L2,
ByteTrack-IoU, Oracle) behind one interface: ``update(boxes) -> tracks``, ``finish()``,
``reset()``; build them by name with :func:`make_tracker`.  Association is a set of
registered policies (:mod:`~i24_track.trackers.policies`: ``COSTS``, ``SOLVERS``,
``CASCADES``) that the presets name."""

from __future__ import annotations

from i24_track.trackers.cascades import ByteCascade, Cascade, Matching, SingleCascade
from i24_track.trackers.config import TrackerConfig, load_tracker_config
from i24_track.trackers.kalman_tracker import KalmanTracker
from i24_track.trackers.oracle import OracleCascade
from i24_track.trackers.policies import (
    CASCADES,
    COSTS,
    SOLVERS,
    CostFn,
    Registry,
    SolverFn,
    UnknownPolicyError,
)
from i24_track.trackers.registry import TRACKER_NAMES, make_tracker, tracker_config
from i24_track.trackers.track_table import TrackTable

__all__ = ["CASCADES", "COSTS", "SOLVERS", "TRACKER_NAMES", "ByteCascade", "Cascade",
           "CostFn", "KalmanTracker", "Matching", "OracleCascade",
           "Registry", "SingleCascade", "SolverFn", "TrackTable", "TrackerConfig",
           "UnknownPolicyError", "load_tracker_config", "make_tracker", "tracker_config"]

"""The benchmark's trackers in roadway coordinates (SORT, IOUT, KIOU, ByteTrack-L2,
ByteTrack-IoU, Oracle) behind one interface: ``update(boxes) -> tracks``, ``finish()``,
``reset()``; build them by name with :func:`make_tracker`."""

from i24_track.trackers.config import TrackerConfig, load_tracker_config
from i24_track.trackers.kalman_tracker import KalmanTracker
from i24_track.trackers.oracle import OracleTracker
from i24_track.trackers.registry import TRACKER_NAMES, make_tracker, tracker_config

__all__ = ["TRACKER_NAMES", "KalmanTracker", "OracleTracker", "TrackerConfig",
           "load_tracker_config", "make_tracker", "tracker_config"]

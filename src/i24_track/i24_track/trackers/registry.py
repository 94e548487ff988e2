"""Trackers by name, with their defaults from ``config/trackers/<name>.yaml``."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.kalman import KalmanParams
from i24_track.trackers.config import TrackerConfig, load_tracker_config
from i24_track.trackers.kalman_tracker import KalmanTracker
from i24_track.trackers.policies import CASCADES

__all__ = ["TRACKER_NAMES", "config_dir", "make_tracker", "tracker_config"]

TRACKER_NAMES = ("sort", "iout", "kiou", "bytetrack_l2", "bytetrack_iou", "oracle")


def config_dir() -> Path:
    """``config/trackers`` of the installed package, else of the source tree."""
    for base in (Path(sys.prefix) / "share" / "i24_track", Path(__file__).resolve().parents[2]):
        if (base / "config" / "trackers").is_dir():
            return base / "config" / "trackers"
    raise I24Error("i24_track's config/trackers folder is missing")


def tracker_config(name: str, **overrides: Any) -> TrackerConfig:
    """The named tracker's defaults, with ``overrides`` applied."""
    if name not in TRACKER_NAMES:
        raise I24Error(f"unknown tracker {name!r}; known: {', '.join(TRACKER_NAMES)}")
    return load_tracker_config(config_dir() / f"{name}.yaml").replace(**overrides)


def make_tracker(name: str, *, truth: Iterable[TracksArray] | None = None,
                 ids: Iterator[int] | None = None, kalman: KalmanParams | None = None,
                 record: bool = True,
                 class_sizes: Mapping[int, Sequence[float]] | None = None,
                 **overrides: Any) -> KalmanTracker:
    """Build a tracker by name (a cascade that needs ``truth``, TracksArray per stamp: the
    ``oracle``); ``record``: keep the trajectories for :meth:`KalmanTracker.finish`;
    ``class_sizes``: class id -> mean (l, w, h) ft size priors (e.g. a calibration's
    ``class_sizes``) over ``kalman``'s (default: :data:`~i24_msgs_py.classes.MEAN_SIZE_FT`);
    ``overrides``: config fields (policy names among them)."""
    config = tracker_config(name, **overrides)
    kalman = (kalman or KalmanParams()).with_class_sizes(class_sizes)
    if CASCADES.get(config.association).reuses_ids and truth is None:
        raise I24Error(f"tracker {name}: the oracle tracker needs the truth tracks")
    return KalmanTracker(config, kalman, ids, record, truth=truth)

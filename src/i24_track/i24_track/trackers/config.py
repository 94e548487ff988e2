"""Tracker configuration: one validated dataclass for every tracker of the benchmark, with
per-tracker defaults in ``config/trackers/<name>.yaml`` (the seed's Table 3)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from i24_msgs_py.errors import I24Error

__all__ = ["TrackerConfig", "load_tracker_config"]

_CHOICES = {"association": ("byte", "single"), "metric": ("l2", "iou"),
            "solver": ("hungarian", "greedy"), "motion": ("kalman", "none")}


@dataclass(frozen=True)
class TrackerConfig:
    """How a tracker associates boxes and when tracks are born and end.

    Attributes:
        name: registry name.
        association: ``byte`` (three stages over high / low boxes, and the overlap stage) or
            ``single`` (one stage over every box above ``min_confidence``).
        metric: ``l2`` (footprint-centre distance, gate ``max_distance_ft``) or ``iou``
            (bird's-eye IoU, gate ``min_iou``).
        solver: ``hungarian`` or ``greedy``.
        motion: ``kalman`` (predict to each stamp) or ``none`` (the last box stands).
        min_confidence: boxes below are dropped (sigma_high).
        high: the byte stages' split (tau_high); births need ``high + birth_margin``.
        low: (byte) the second stage takes boxes with low < score < high (ByteTrack: 0.1).
        nms_iou: state-space NMS of the cameras' boxes before association.
        max_age_s: t_max, seconds without a match before a track ends.
        min_hits: matches before a track is confirmed.
        min_length: recorded states a trajectory needs to be reported.
        speed_prior_radius_ft: a new track starts at the mean speed of the tracks of its
            lane (else direction) within this distance; 0: the fitted mean speed.
        duplicate_iou: of two tracks whose footprints overlap this much the younger ends
            (ByteTrack's duplicate removal; 1 disables).  Footprints of two vehicles never
            overlap, so the default is the NMS threshold.
        birth_nms_iou: a box overlapping a confirmed track by more starts no track.
        overlap_match: (byte) a last stage matching still-unmatched confirmed tracks with
            the high boxes they overlap by more than ``birth_nms_iou``: the NMS rule of one
            vehicle, for boxes the L2 gate rejects (a drifted camera at a hand-off).
    """

    name: str = "bytetrack_l2"
    association: str = "byte"
    metric: str = "l2"
    solver: str = "hungarian"
    motion: str = "kalman"
    min_confidence: float = 0.01
    high: float = 0.4
    low: float = 0.1
    birth_margin: float = 0.1
    max_distance_ft: float = 10.0
    min_iou: float = 0.1
    nms_iou: float = 0.1
    max_age_s: float = 2.0
    min_hits: int = 2
    min_length: int = 10
    speed_prior_radius_ft: float = 300.0
    duplicate_iou: float = 0.1
    birth_nms_iou: float = 0.1
    overlap_match: bool = True

    def __post_init__(self) -> None:
        for key, options in _CHOICES.items():
            if getattr(self, key) not in options:
                raise I24Error(f"tracker {self.name}: {key} must be one of "
                               f"{', '.join(options)}, got {getattr(self, key)!r}")
        for key in ("min_confidence", "high", "low", "min_iou", "nms_iou", "birth_margin",
                    "duplicate_iou", "birth_nms_iou"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise I24Error(f"tracker {self.name}: {key} must be in [0, 1], got "
                               f"{getattr(self, key)}")
        if self.association == "byte" and not self.low < self.high:
            raise I24Error(f"tracker {self.name}: low must be below high (the second stage "
                           f"takes low < score < high), got low {self.low}, high {self.high}")
        if not isinstance(self.overlap_match, bool):
            raise I24Error(f"tracker {self.name}: overlap_match must be true or false, got "
                           f"{self.overlap_match!r}")
        if self.speed_prior_radius_ft < 0:
            raise I24Error(f"tracker {self.name}: speed_prior_radius_ft must be >= 0")
        for key in ("max_distance_ft", "max_age_s"):
            if not getattr(self, key) > 0:
                raise I24Error(f"tracker {self.name}: {key} must be > 0")
        if self.min_hits < 1 or self.min_length < 1:
            raise I24Error(f"tracker {self.name}: min_hits and min_length must be >= 1")

    def replace(self, **changes: Any) -> TrackerConfig:
        """A copy with ``changes`` (validated; unknown keys are an error naming them)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise I24Error(f"tracker {self.name}: unknown parameter(s) "
                           f"{', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)


def load_tracker_config(path: str | Path) -> TrackerConfig:
    """Read a tracker YAML file (keys: the fields of :class:`TrackerConfig`)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise I24Error(f"{path}: no such tracker config") from None
    except yaml.YAMLError as exc:
        raise I24Error(f"{path}: not valid YAML ({exc})") from None
    try:
        return TrackerConfig().replace(**data)
    except (I24Error, TypeError) as exc:
        raise I24Error(f"{path}: {exc}") from None

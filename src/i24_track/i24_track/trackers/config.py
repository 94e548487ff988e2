"""Tracker configuration: one validated dataclass for every tracker of the benchmark, with
per-tracker defaults in ``config/trackers/<name>.yaml`` (the seed's Table 3).  A preset names
its association policies (``association``, ``metric``, ``solver``), looked up in the
registries of :mod:`~i24_track.trackers.policies`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import bind, check_settings, load_settings, setting
from i24_track.trackers.policies import CASCADES, COSTS, SOLVERS

__all__ = ["TrackerConfig", "load_tracker_config"]

_MOTIONS = ("kalman", "none")


@dataclass(frozen=True)
class TrackerConfig:
    """How a tracker associates boxes and when tracks are born and end.

    Attributes:
        name: registry name.
        association: the cascade policy (:data:`~i24_track.trackers.policies.CASCADES`):
            ``byte`` (three stages over high / low boxes, and the overlap stage),
            ``single`` (one stage over every box above ``min_confidence``) or ``oracle``
            (truth identities; needs the truth).
        metric: the cost policy (:data:`~i24_track.trackers.policies.COSTS`): ``l2``
            (footprint-centre distance, gate ``max_distance_ft``) or ``iou`` (bird's-eye
            IoU, gate ``min_iou``).
        solver: the solver policy (:data:`~i24_track.trackers.policies.SOLVERS`):
            ``hungarian`` or ``greedy``.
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
        coast_speed_blend: each step, a confirmed track left unmatched moves its speed
            this fraction of the way to the mean speed of the tracks matched in the step
            in its lane (else its direction) in the bins of ``coast_speed_radius_ft``
            around it (:func:`~i24_track.trackers.traffic.lane_speed`): in a queue
            traffic slows together, so a coasting track slows with it instead of running
            on at its last speed (0 disables; kalman motion only).
        coast_speed_radius_ft: the bins' length along the road (ft).
    """

    name: str = "bytetrack_l2"
    association: str = setting("byte", doc="cascade policy (trackers.policies.CASCADES)")
    metric: str = setting("l2", doc="cost policy (trackers.policies.COSTS)")
    solver: str = setting("hungarian", doc="solver policy (trackers.policies.SOLVERS)")
    motion: str = setting("kalman", choices=_MOTIONS, doc="kalman: predict to each stamp; "
                          "none: the last box stands")
    min_confidence: float = setting(0.01, ge=0, le=1, doc="boxes below are dropped")
    high: float = setting(0.4, ge=0, le=1, doc="the byte stages' split (tau_high)")
    low: float = setting(0.1, ge=0, le=1, doc="byte: the second stage's lower score")
    birth_margin: float = setting(0.1, ge=0, le=1, doc="births need high + birth_margin")
    max_distance_ft: float = setting(10.0, gt=0, doc="l2 gate (ft)")
    min_iou: float = setting(0.1, ge=0, le=1, doc="iou gate")
    nms_iou: float = setting(0.1, ge=0, le=1, doc="state-space NMS of the cameras' boxes")
    max_age_s: float = setting(2.0, gt=0, doc="t_max: seconds unmatched before a track ends")
    min_hits: int = setting(2, ge=1, doc="matches before a track is confirmed")
    min_length: int = setting(10, ge=1, doc="states a reported trajectory needs")
    speed_prior_radius_ft: float = setting(300.0, ge=0, doc="a new track's speed prior: the "
                                           "tracks of its lane within this (ft; 0: fitted)")
    duplicate_iou: float = setting(0.1, ge=0, le=1, doc="duplicate track removal (1: off)")
    birth_nms_iou: float = setting(0.1, ge=0, le=1, doc="a box overlapping a confirmed "
                                   "track more starts no track")
    overlap_match: bool = setting(True, doc="byte: last stage by overlap")
    coast_speed_blend: float = setting(0.3, ge=0, le=1, doc="a coasting track's speed moves "
                                       "this far to its lane's each step (0: off)")
    coast_speed_radius_ft: float = setting(150.0, gt=0, doc="the lane's tracks in bins of "
                                           "this length (ft)")

    def __post_init__(self) -> None:
        where = f"tracker {self.name}: "
        cascade = CASCADES.get(self.association, where)
        COSTS.get(self.metric, where)
        SOLVERS.get(self.solver, where)
        if not isinstance(self.overlap_match, bool):
            raise ConfigError(f"tracker {self.name}: overlap_match must be true or false, got "
                              f"{self.overlap_match!r}")
        check_settings(self, f"tracker {self.name}")
        cascade.check(self)

    def replace(self, **changes: Any) -> TrackerConfig:
        """A copy with ``changes``, typed and checked as a YAML file's (unknown keys and
        wrong types are an error naming them)."""
        return bind(TrackerConfig, {**dataclasses.asdict(self), **changes},
                    f"tracker {changes.get('name', self.name)}")


def load_tracker_config(path: str | Path) -> TrackerConfig:
    """Read a tracker YAML file (keys: the fields of :class:`TrackerConfig`)."""
    return load_settings(TrackerConfig, path, what="tracker config")

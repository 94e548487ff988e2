"""Cascade policies: the stages that match one step's boxes to the tracks, and which of the
boxes left over start tracks.  Registered in :data:`~i24_track.trackers.policies.CASCADES`
(a preset's ``association``): ``single`` (SORT, IOUT, KIOU), ``byte`` (ByteTrack's high /
low stages and the overlap stage) and ``oracle`` (:mod:`~i24_track.trackers.oracle`).

A cascade gets the tracker as a :class:`TrackerView`: its table, step count, and
``associate`` (the preset's cost and solver on some tracks and boxes).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Protocol

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray
from i24_msgs_py.errors import ConfigError
from i24_track.step import Step
from i24_track.trackers import births
from i24_track.trackers.policies import CASCADES, COSTS, CostFn
from i24_track.trackers.track_table import TrackTable

if TYPE_CHECKING:
    from i24_track.trackers.config import TrackerConfig

__all__ = ["ByteCascade", "Cascade", "Matching", "SingleCascade", "TrackerView",
           "box_footprints", "without"]

_EMPTY = np.zeros(0, np.int64)


def box_footprints(b: RoadwayBoxesArray, index: np.ndarray) -> births.Footprints:
    """Footprints of boxes ``index`` of ``b``."""
    return b.x[index], b.y[index], b.length[index], b.width[index], b.direction[index]


def without(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """``np.setdiff1d(a, b)`` for indices in ``[0, n)`` (``a`` sorted and unique), by a
    mask instead of sorting."""
    mask = np.zeros(n, bool)
    mask[a] = True
    mask[b] = False
    return np.flatnonzero(mask)


@dataclass(frozen=True)
class Matching:
    """One step's association.

    Attributes:
        tracks, boxes: (K,) matched track rows and box rows.  unmatched: (U,) box rows
            left over (birth candidates).
        box_ids: (N,) an identity per box of the step for the tracks it starts (the
            Oracle's truth ids), or None: new tracks take the tracker's next ids.
    """

    tracks: np.ndarray
    boxes: np.ndarray
    unmatched: np.ndarray
    box_ids: np.ndarray | None = None


class TrackerView(Protocol):
    """What a cascade sees of the tracker."""

    config: TrackerConfig
    tracks: TrackTable
    steps: int

    def associate(self, tracks: np.ndarray, step: Step, dets: np.ndarray,
                  cost: CostFn | None = None, gate: TrackerConfig | None = None
                  ) -> tuple[np.ndarray, np.ndarray]: ...

    def drop(self, reason: str, n: int) -> None: ...


class Cascade(ABC):
    """Base of the cascade policies: :meth:`match` (abstract) and the birth rule.

    ``reuses_ids``: a track id may come back after its track ended (the Oracle's)."""

    reuses_ids: ClassVar[bool] = False

    def __init__(self, config: TrackerConfig, truth: Iterable[TracksArray] | None = None
                 ) -> None:
        self.config = config

    @classmethod
    def check(cls, config: TrackerConfig) -> None:
        """Raise :class:`ConfigError` if ``config`` does not suit this cascade (the
        base: every config does)."""
        return None

    @abstractmethod
    def match(self, tracker: TrackerView, step: Step) -> Matching:
        """Match the step's (fused) boxes to the tracks."""

    def birth_threshold(self) -> float:
        """The confidence a leftover box needs to start a track."""
        return self.config.min_confidence

    def births(self, tracker: TrackerView, step: Step, matching: Matching
               ) -> tuple[np.ndarray, np.ndarray | None]:
        """(box rows that start tracks, their ids or None): leftover boxes confident
        enough and not explained by a live track (:func:`births.explained`), after the
        matches are applied."""
        cfg, b, tab = self.config, step.boxes, tracker.tracks
        dets = matching.unmatched
        dets = dets[b.confidences[dets] >= self.birth_threshold()]
        live = np.flatnonzero(tab.hits >= cfg.min_hits)
        x = tab.x[live]
        alive = (x[:, 0], x[:, 1], x[:, 2], x[:, 3], tab.direction[live])
        return dets[~births.explained(box_footprints(b, dets), alive,
                                      cfg.birth_nms_iou)], None


@CASCADES.register("single")
class SingleCascade(Cascade):
    """One stage over every box: confirmed tracks first, then tentative ones."""

    def match(self, tracker: TrackerView, step: Step) -> Matching:
        hits, n_b = tracker.tracks.hits, len(step.boxes)
        confirmed = np.flatnonzero(hits >= self.config.min_hits)
        tentative = np.flatnonzero(hits < self.config.min_hits)
        every = np.arange(n_b)
        t1, d1 = tracker.associate(confirmed, step, every)
        t2, d2 = tracker.associate(tentative, step, without(every, d1, n_b))
        matched_d = np.concatenate([d1, d2])
        return Matching(np.concatenate([t1, t2]), matched_d, without(every, matched_d, n_b))


@CASCADES.register("byte")
class ByteCascade(Cascade):
    """ByteTrack: confirmed tracks to high boxes (score >= ``high``), tracks matched in the
    last step to low boxes (``low`` < score < ``high``), tentative tracks to the high boxes
    left, then (``overlap_match``) confirmed tracks still unmatched to high boxes they
    overlap by IoU > ``birth_nms_iou``.  Births need ``high + birth_margin``."""

    def __init__(self, config: TrackerConfig, truth: Iterable[TracksArray] | None = None
                 ) -> None:
        super().__init__(config)
        # the overlap stage: IoU above the NMS threshold of one vehicle
        self._overlap_cost = COSTS.get("iou")
        self._overlap_gate = config.replace(min_iou=min(config.birth_nms_iou + 1e-9, 1.0))

    @classmethod
    def check(cls, config: TrackerConfig) -> None:
        if not config.low < config.high:
            raise ConfigError(f"tracker {config.name}: low must be below high (the second "
                           f"stage takes low < score < high), got low {config.low}, high "
                           f"{config.high}")

    def birth_threshold(self) -> float:
        return self.config.high + self.config.birth_margin

    def match(self, tracker: TrackerView, step: Step) -> Matching:
        b, cfg, tab = step.boxes, self.config, tracker.tracks
        n_t, n_b = len(tab), len(b)
        confirmed = np.flatnonzero(tab.hits >= cfg.min_hits)
        tentative = np.flatnonzero(tab.hits < cfg.min_hits)
        high = np.flatnonzero(b.confidences >= cfg.high)
        low = np.flatnonzero((b.confidences < cfg.high) & (b.confidences > cfg.low))
        t1, d1 = tracker.associate(confirmed, step, high)
        # low boxes only continue tracks that were tracked (matched) in the last step, as
        # ByteTrack's r_tracked_stracks: a lost track is not revived by a weak box
        tracked = confirmed[tab.last_step[confirmed] == tracker.steps - 1]
        t2, d2 = tracker.associate(without(tracked, t1, n_t), step, low)
        left_high = without(high, d1, n_b)
        t3, d3 = tracker.associate(tentative, step, left_high)
        left_high = without(left_high, d3, n_b)
        t4, d4 = tracker.associate(without(confirmed, np.concatenate([t1, t2]), n_t), step,
                                   left_high if cfg.overlap_match else _EMPTY,
                                   self._overlap_cost, self._overlap_gate)
        return Matching(np.concatenate([t1, t2, t3, t4]), np.concatenate([d1, d2, d3, d4]),
                        without(left_high, d4, n_b))

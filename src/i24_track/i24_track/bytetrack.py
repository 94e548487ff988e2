"""ByteTrack in roadway coordinates (Zhang et al., ECCV 2022), L2 or IoU association.

One processor step per call of :meth:`ByteTrack.update`: ``fuse`` (state-space NMS of the
cameras' boxes), ``predict``, ``associate`` (1: active + lost tracks vs high-score boxes,
2: still-unmatched active tracks vs low-score boxes, 3: tentative tracks vs leftover high
boxes), ``update``, ``spawn`` (leftover boxes with score >= high + 0.1, confirmed on their
next match), ``prune`` (tracks without a match for ``max_age_s`` end).  Defaults: the seed's
Table 3 (sigma_high 0.01, NMS 0.1, d_max 10 ft, tau_high 0.4, t_max 2 s).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray, TrackStatus
from scipy.optimize import linear_sum_assignment

from i24_track.iou import intervals, pairwise_iou, pairwise_iou_sparse
from i24_track.kalman import KalmanBank, KalmanParams

__all__ = ["ByteTrack", "ByteTrackConfig", "Trajectory"]

_NS = 1e9


@dataclass(frozen=True)
class ByteTrackConfig:
    """Parameters (validated).

    Attributes:
        metric: ``"l2"`` (back-bottom-centre distance) or ``"iou"`` (bird's-eye IoU).
        min_confidence: boxes below are dropped (sigma_high).  high: tau_high.
        max_distance_ft: L2 gate.  min_iou: IoU gate.  nms_iou: fusion threshold.
        max_age_s: t_max.  low_stage_factor: gate multiplier for the low-score stage.
    """

    metric: str = "l2"
    min_confidence: float = 0.01
    high: float = 0.4
    max_distance_ft: float = 10.0
    min_iou: float = 0.1
    nms_iou: float = 0.1
    max_age_s: float = 2.0
    low_stage_factor: float = 1.0

    def __post_init__(self) -> None:
        if self.metric not in ("l2", "iou"):
            raise ValueError(f"ByteTrackConfig.metric: 'l2' or 'iou', got {self.metric!r}")
        for name in ("min_confidence", "high", "min_iou", "nms_iou"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"ByteTrackConfig.{name}: must be in [0, 1]")
        if self.max_distance_ft <= 0 or self.max_age_s <= 0:
            raise ValueError("ByteTrackConfig: max_distance_ft and max_age_s must be > 0")


@dataclass
class Trajectory:
    """One track: its id and its state at every stamp it was matched (birth included)."""

    id: int
    stamps: list[int] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)
    cls: int = 0
    direction: int = 1


def nms(boxes: RoadwayBoxesArray, threshold: float) -> np.ndarray:
    """Indices kept by greedy NMS on bird's-eye IoU, highest confidence first."""
    order = np.argsort(-boxes.confidences, kind="stable")
    iv = intervals(boxes.x, boxes.y, boxes.length, boxes.width, boxes.direction)
    i, j, iou = pairwise_iou_sparse(iv, iv)
    over = (iou > threshold) & (i != j)
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    suppressed = np.zeros(len(order), bool)
    pairs = sorted(zip(rank[i[over]], rank[j[over]], strict=True))
    by_rank: dict[int, list[int]] = {}
    for a, b in pairs:
        by_rank.setdefault(int(a), []).append(int(b))
    for r in range(len(order)):  # greedy over the few overlapping boxes only
        if suppressed[r]:
            continue
        for b in by_rank.get(r, ()):
            if b > r:
                suppressed[b] = True
    return np.sort(order[~suppressed])


class ByteTrack:
    """The tracker.  ``update(boxes)`` returns the current tracks; ``finish()`` all
    trajectories.  Ids come from the injected ``ids`` iterator (default 0, 1, 2, ...)."""

    def __init__(self, config: ByteTrackConfig | None = None,
                 kalman: KalmanParams | None = None, ids: Iterator[int] | None = None) -> None:
        self.config = config or ByteTrackConfig()
        self._kalman_params = kalman or KalmanParams()
        self._ids = ids if ids is not None else itertools.count()
        self.reset()

    def reset(self) -> None:
        """Forget every track (ids continue from the injected source)."""
        self.bank = KalmanBank(self._kalman_params)
        self.track_ids = np.zeros(0, np.int64)
        self.last_seen = np.zeros(0, np.int64)
        self.stamp = np.zeros(0, np.int64)
        self.hits = np.zeros(0, np.int64)
        self.direction = np.zeros(0, np.int8)
        self.cls = np.zeros(0, np.uint8)
        self.conf = np.zeros(0, np.float32)
        self.trajectories: dict[int, Trajectory] = {}
        self.finished: list[Trajectory] = []
        self.dropped = 0

    # -- steps --------------------------------------------------------------------------
    def fuse(self, boxes: RoadwayBoxesArray) -> RoadwayBoxesArray:
        ok = (np.isfinite(boxes.x) & np.isfinite(boxes.y) & (boxes.length > 0)
              & (boxes.width > 0) & (boxes.height > 0)
              & (boxes.confidences >= self.config.min_confidence))
        self.dropped += int((~ok).sum())
        boxes = boxes.select(ok)
        return boxes.select(nms(boxes, self.config.nms_iou)) if len(boxes) else boxes

    def predict(self, stamp_ns: int) -> None:
        dt = np.maximum(stamp_ns - self.stamp, 0) / _NS
        self.bank.predict(dt)
        self.stamp = np.full(len(self.stamp), stamp_ns, np.int64)

    def _cost(self, tracks: np.ndarray, boxes: RoadwayBoxesArray, dets: np.ndarray,
              factor: float = 1.0) -> np.ndarray:
        """Cost (T, D); inf where the pair is gated out or directions differ."""
        x = self.bank.x[tracks]
        if self.config.metric == "l2":
            d = np.hypot(x[:, 0, None] - boxes.x[dets][None], x[:, 1, None] - boxes.y[dets][None])
            cost = np.where(d <= self.config.max_distance_ft * factor, d, np.inf)
        else:
            a = intervals(x[:, 0], x[:, 1], x[:, 2], x[:, 3], self.direction[tracks])
            b = intervals(boxes.x[dets], boxes.y[dets], boxes.length[dets], boxes.width[dets],
                          boxes.direction[dets])
            iou = pairwise_iou(a, b)
            cost = np.where(iou >= self.config.min_iou, 1.0 - iou, np.inf)
        same = self.direction[tracks][:, None] == boxes.direction[dets][None]
        return np.where(same, cost, np.inf)

    def associate(self, tracks: np.ndarray, boxes: RoadwayBoxesArray, dets: np.ndarray,
                  factor: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Hungarian matching of ``tracks`` to ``dets``: matched (track, det) index arrays."""
        if len(tracks) == 0 or len(dets) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        cost = self._cost(tracks, boxes, dets, factor)
        finite = np.isfinite(cost)
        rows, cols = linear_sum_assignment(np.where(finite, cost, 1e9))
        ok = finite[rows, cols]
        return tracks[rows[ok]], dets[cols[ok]]

    def apply(self, t: np.ndarray, d: np.ndarray, boxes: RoadwayBoxesArray, stamp: int) -> None:
        meas = np.column_stack([boxes.x, boxes.y, boxes.length, boxes.width, boxes.height])[d]
        self.bank.update(t, meas)
        self.last_seen[t] = stamp
        self.hits[t] += 1
        self.cls[t] = boxes.classes[d]
        self.conf[t] = boxes.confidences[d]

    def spawn(self, boxes: RoadwayBoxesArray, dets: np.ndarray, stamp: int) -> None:
        dets = dets[boxes.confidences[dets] >= self.config.high + 0.1]
        n = len(dets)
        if n == 0:
            return
        meas = np.column_stack([boxes.x, boxes.y, boxes.length, boxes.width, boxes.height])[dets]
        self.bank.spawn(meas, boxes.direction[dets].astype(np.float64))
        new_ids = np.array([next(self._ids) for _ in range(n)], np.int64)
        self.track_ids = np.concatenate([self.track_ids, new_ids])
        self.last_seen = np.concatenate([self.last_seen, np.full(n, stamp)])
        self.stamp = np.concatenate([self.stamp, np.full(n, stamp)])
        self.hits = np.concatenate([self.hits, np.ones(n, np.int64)])
        self.direction = np.concatenate([self.direction, boxes.direction[dets]])
        self.cls = np.concatenate([self.cls, boxes.classes[dets]])
        self.conf = np.concatenate([self.conf, boxes.confidences[dets]])
        for tid, d in zip(new_ids, dets, strict=True):
            self.trajectories[int(tid)] = Trajectory(int(tid), cls=int(boxes.classes[d]),
                                                     direction=int(boxes.direction[d]))

    def prune(self, stamp: int) -> None:
        age = (stamp - self.last_seen) / _NS
        dead = (age > self.config.max_age_s) | ((self.hits < 2) & (age > 0))
        for tid, hits in zip(self.track_ids[dead], self.hits[dead], strict=True):
            traj = self.trajectories.pop(int(tid))
            if hits >= 2:  # unconfirmed births vanish without a trajectory
                self.finished.append(traj)
        keep = ~dead
        self.bank.keep(keep)
        for name in ("track_ids", "last_seen", "stamp", "hits", "direction", "cls", "conf"):
            setattr(self, name, getattr(self, name)[keep])

    # -- API ----------------------------------------------------------------------------
    def update(self, boxes: RoadwayBoxesArray) -> TracksArray:
        """One step with every camera's boxes of one time (stamp = ``boxes.stamp_ns``)."""
        stamp = int(boxes.stamp_ns)
        boxes = self.fuse(boxes)
        self.predict(stamp)
        high = np.flatnonzero(boxes.confidences >= self.config.high)
        low = np.flatnonzero(boxes.confidences < self.config.high)
        confirmed = np.flatnonzero(self.hits >= 2)
        tentative = np.flatnonzero(self.hits < 2)
        t1, d1 = self.associate(confirmed, boxes, high)
        self.apply(t1, d1, boxes, stamp)
        left_tracks = np.setdiff1d(confirmed, t1)
        t2, d2 = self.associate(left_tracks, boxes, low, self.config.low_stage_factor)
        self.apply(t2, d2, boxes, stamp)
        left_high = np.setdiff1d(high, d1)
        t3, d3 = self.associate(tentative, boxes, left_high)
        self.apply(t3, d3, boxes, stamp)
        self.spawn(boxes, np.setdiff1d(left_high, d3), stamp)
        self.prune(stamp)
        self._record(stamp)
        return self.current(stamp)

    def _record(self, stamp: int) -> None:
        live = np.flatnonzero(self.last_seen == stamp)  # births too: kept once confirmed
        for k in live:
            traj = self.trajectories[int(self.track_ids[k])]
            traj.stamps.append(stamp)
            traj.states.append(self.bank.x[k].copy())

    def current(self, stamp: int) -> TracksArray:
        """Confirmed tracks at ``stamp`` (matched now: CONFIRMED, coasting: LOST)."""
        sel = np.flatnonzero(self.hits >= 2)
        x = self.bank.x[sel]
        status = np.where(self.last_seen[sel] == stamp, TrackStatus.CONFIRMED, TrackStatus.LOST)
        return TracksArray(stamp_ns=stamp, ids=self.track_ids[sel].astype(np.uint64),
                           x=x[:, 0], y=x[:, 1], length=x[:, 2], width=x[:, 3], height=x[:, 4],
                           speed=x[:, 5], direction=self.direction[sel], classes=self.cls[sel],
                           confidences=self.conf[sel], status=status)

    def finish(self) -> list[Trajectory]:
        """End every live track; the trajectories of every confirmed track, by id."""
        confirmed = {int(i) for i in self.track_ids[self.hits >= 2]}
        done = self.finished + [t for t in self.trajectories.values() if t.id in confirmed]
        self.trajectories = {}
        self.finished = []
        return sorted(done, key=lambda t: t.id)

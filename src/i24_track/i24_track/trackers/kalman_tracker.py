"""The shared processor of SORT, IOUT, KIOU and ByteTrack: one Kalman bank of tracks, the
associator chosen by :class:`~i24_track.trackers.config.TrackerConfig`.

Each :meth:`KalmanTracker.update` runs ``fuse`` (drop bad boxes, state-space NMS),
``predict``, ``associate`` (ByteTrack's three stages, or one stage), ``apply`` (Kalman
update of the matched tracks), ``spawn`` and ``prune``, the way the seed's baseline code
shares one Kalman tracker and swaps only the association.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray, TrackStatus
from i24_track.assignment import sparse_assignment
from i24_track.kalman import KalmanBank, KalmanParams
from i24_track.nms import nms
from i24_track.trackers.config import TrackerConfig
from i24_track.trackers.gating import gated_costs
from i24_track.trajectories import Trajectory

__all__ = ["KalmanTracker", "fuse_boxes"]

_NS = 1e9
_EMPTY = np.zeros(0, np.int64)
_PER_TRACK = ("track_ids", "last_seen", "stamp", "hits", "direction", "cls", "conf")


def fuse_boxes(boxes: RoadwayBoxesArray, config: TrackerConfig,
               dropped: dict[str, int]) -> RoadwayBoxesArray:
    """One step's boxes of every camera, cleaned and merged: non-finite, non-positive and
    low-confidence boxes are dropped, overlapping ones merged by state-space NMS; every drop
    is counted by reason in ``dropped``."""
    def drop(reason: str, n: int) -> None:
        if n:
            dropped[reason] = dropped.get(reason, 0) + int(n)

    finite = np.isfinite(boxes.x) & np.isfinite(boxes.y) & np.isfinite(boxes.length)
    sized = (boxes.length > 0) & (boxes.width > 0) & (boxes.height > 0)
    confident = boxes.confidences >= config.min_confidence
    drop("nonfinite", (~finite).sum())
    drop("bad_size", (finite & ~sized).sum())
    drop("low_confidence", (finite & sized & ~confident).sum())
    boxes = boxes.select(finite & sized & confident)
    keep = nms(boxes.x, boxes.y, boxes.length, boxes.width, boxes.direction,
               boxes.confidences, config.nms_iou)
    drop("merged_by_nms", len(boxes) - len(keep))
    return boxes.select(keep)


class KalmanTracker:
    """Tracks in roadway coordinates; ids from the injected ``ids`` iterator."""

    def __init__(self, config: TrackerConfig | None = None, kalman: KalmanParams | None = None,
                 ids: Iterator[int] | None = None) -> None:
        self.config = config or TrackerConfig()
        self._kalman = kalman or KalmanParams()
        self._ids = ids if ids is not None else itertools.count()
        self.reset()

    def reset(self) -> None:
        """Forget every track and count (ids continue from the injected source)."""
        self.bank = KalmanBank(self._kalman)
        self.track_ids, self.last_seen, self.stamp, self.hits = (
            np.zeros(0, np.int64) for _ in range(4))
        self.direction = np.zeros(0, np.int8)
        self.cls = np.zeros(0, np.uint8)
        self.conf = np.zeros(0, np.float32)
        self.trajectories: dict[int, Trajectory] = {}
        self.finished: list[Trajectory] = []
        self.dropped: dict[str, int] = {}
        self.last_stamp: int | None = None

    def _drop(self, reason: str, n: int) -> None:
        if n:
            self.dropped[reason] = self.dropped.get(reason, 0) + int(n)

    # -- steps --------------------------------------------------------------------------
    def fuse(self, boxes: RoadwayBoxesArray) -> RoadwayBoxesArray:
        """Drop non-finite, non-positive or low-confidence boxes; merge cameras (NMS)."""
        return fuse_boxes(boxes, self.config, self.dropped)

    def predict(self, stamp_ns: int) -> None:
        """Advance every track to ``stamp_ns`` (no-op for ``motion: none``)."""
        if self.config.motion == "kalman":
            self.bank.predict(np.maximum(stamp_ns - self.stamp, 0) / _NS)
        self.stamp = np.full(len(self.stamp), stamp_ns, np.int64)

    def associate(self, tracks: np.ndarray, boxes: RoadwayBoxesArray, dets: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Match track indices to box indices with the configured metric and solver."""
        if len(tracks) == 0 or len(dets) == 0:
            return _EMPTY, _EMPTY
        x = self.bank.x[tracks]
        cfg = self.config
        i, j, cost = gated_costs(
            (x[:, 0], x[:, 1], x[:, 2], x[:, 3], self.direction[tracks]),
            (boxes.x[dets], boxes.y[dets], boxes.length[dets], boxes.width[dets],
             boxes.direction[dets]), cfg.metric, cfg.max_distance_ft, cfg.min_iou)
        r, c = sparse_assignment(i, j, cost, len(tracks), len(dets), cfg.solver)
        return tracks[r], dets[c]

    def apply(self, t: np.ndarray, d: np.ndarray, boxes: RoadwayBoxesArray, stamp: int) -> None:
        """Kalman update of tracks ``t`` with boxes ``d`` (or take the box, ``motion: none``)."""
        meas = np.column_stack([boxes.x, boxes.y, boxes.length, boxes.width, boxes.height])[d]
        if self.config.motion == "kalman":
            self.bank.update(t, meas)
        else:
            self.bank.x[t, :5] = meas
        self.last_seen[t] = stamp
        self.hits[t] += 1
        self.cls[t] = boxes.classes[d]
        self.conf[t] = boxes.confidences[d]

    def spawn(self, boxes: RoadwayBoxesArray, dets: np.ndarray, stamp: int) -> None:
        """New tentative tracks from unmatched, confident boxes."""
        cfg = self.config
        threshold = (cfg.high + cfg.birth_margin if cfg.association == "byte"
                     else cfg.min_confidence)
        dets = dets[boxes.confidences[dets] >= threshold]
        n = len(dets)
        if n == 0:
            return
        meas = np.column_stack([boxes.x, boxes.y, boxes.length, boxes.width, boxes.height])[dets]
        self.bank.spawn(meas, boxes.direction[dets].astype(np.float64))
        new_ids = np.fromiter(itertools.islice(self._ids, n), np.int64, n)
        for name, values in (("track_ids", new_ids), ("last_seen", np.full(n, stamp)),
                             ("stamp", np.full(n, stamp)), ("hits", np.ones(n, np.int64)),
                             ("direction", boxes.direction[dets]),
                             ("cls", boxes.classes[dets]), ("conf", boxes.confidences[dets])):
            setattr(self, name, np.concatenate([getattr(self, name), values]))
        for tid, d in zip(new_ids.tolist(), dets.tolist(), strict=True):
            self.trajectories[tid] = Trajectory(tid, int(boxes.classes[d]),
                                                int(boxes.direction[d]))

    def prune(self, stamp: int) -> None:
        """End tracks unmatched for longer than t_max, and tentative ones unmatched now."""
        age = (stamp - self.last_seen) / _NS
        tentative = self.hits < self.config.min_hits
        dead = (age > self.config.max_age_s + 1e-9) | (tentative & (age > 0))
        for tid, confirmed in zip(self.track_ids[dead].tolist(), (~tentative[dead]).tolist(),
                                  strict=True):
            traj = self.trajectories.pop(tid)
            if confirmed:
                self.finished.append(traj)
        keep = ~dead
        self.bank.keep(keep)
        for name in _PER_TRACK:
            setattr(self, name, getattr(self, name)[keep])

    # -- API ----------------------------------------------------------------------------
    def update(self, boxes: RoadwayBoxesArray) -> TracksArray:
        """One step with every camera's boxes of one time (``boxes.stamp_ns``).

        A step older than the previous one is refused (counted as ``out_of_order``); the
        caller reorders within its latency window.
        """
        stamp = int(boxes.stamp_ns)
        if self.last_stamp is not None and stamp < self.last_stamp:
            self._drop("out_of_order", len(boxes))
            return self.current(self.last_stamp)
        self.last_stamp = stamp
        boxes = self.fuse(boxes)
        self.predict(stamp)
        confirmed = np.flatnonzero(self.hits >= self.config.min_hits)
        tentative = np.flatnonzero(self.hits < self.config.min_hits)
        if self.config.association == "byte":
            high = np.flatnonzero(boxes.confidences >= self.config.high)
            low = np.flatnonzero(boxes.confidences < self.config.high)
            t1, d1 = self.associate(confirmed, boxes, high)
            t2, d2 = self.associate(np.setdiff1d(confirmed, t1), boxes, low)
            left_high = np.setdiff1d(high, d1)
            t3, d3 = self.associate(tentative, boxes, left_high)
            matched_t = np.concatenate([t1, t2, t3])
            matched_d = np.concatenate([d1, d2, d3])
            unmatched = np.setdiff1d(left_high, d3)
        else:
            t1, d1 = self.associate(confirmed, boxes, np.arange(len(boxes)))
            t2, d2 = self.associate(tentative, boxes, np.setdiff1d(np.arange(len(boxes)), d1))
            matched_t, matched_d = np.concatenate([t1, t2]), np.concatenate([d1, d2])
            unmatched = np.setdiff1d(np.arange(len(boxes)), matched_d)
        self.apply(matched_t, matched_d, boxes, stamp)
        self.spawn(boxes, unmatched, stamp)
        self.prune(stamp)
        self._record(stamp)
        return self.current(stamp)

    def _record(self, stamp: int) -> None:
        for k in np.flatnonzero(self.last_seen == stamp).tolist():
            traj = self.trajectories[int(self.track_ids[k])]
            traj.stamps.append(stamp)
            traj.states.append(self.bank.x[k].copy())
            traj.cls, traj.confidence = int(self.cls[k]), float(self.conf[k])

    def current(self, stamp: int) -> TracksArray:
        """Confirmed tracks at ``stamp``: CONFIRMED if matched now, else LOST (coasting)."""
        sel = np.flatnonzero(self.hits >= self.config.min_hits)
        x = self.bank.x[sel]
        status = np.where(self.last_seen[sel] == stamp, TrackStatus.CONFIRMED, TrackStatus.LOST)
        return TracksArray(stamp_ns=stamp, ids=self.track_ids[sel].astype(np.uint64),
                           x=x[:, 0], y=x[:, 1], length=x[:, 2], width=x[:, 3], height=x[:, 4],
                           speed=x[:, 5], direction=self.direction[sel], classes=self.cls[sel],
                           confidences=self.conf[sel], status=status)

    def finish(self) -> list[Trajectory]:
        """End every live track; confirmed trajectories with >= ``min_length`` states."""
        live = [self.trajectories[t] for t in
                self.track_ids[self.hits >= self.config.min_hits].tolist()]
        done = [t for t in self.finished + live if len(t) >= self.config.min_length]
        self.trajectories, self.finished = {}, []
        return sorted(done, key=lambda t: t.id)

"""The shared processor of SORT, IOUT, KIOU, ByteTrack and the Oracle: one Kalman bank of
tracks, the associator chosen by :class:`~i24_track.trackers.config.TrackerConfig`.

Each :meth:`KalmanTracker.update` runs ``fuse`` (drop bad boxes, state-space NMS),
``predict`` (every track to the step's first box stamp), ``match`` (ByteTrack's stages, or
one stage; the Oracle overrides it), ``apply`` (each matched track predicted on to its box's
stamp and updated), ``spawn``, ``predict`` (everyone to the step's stamp) and ``prune``,
the way the seed's baseline code shares one Kalman tracker and swaps only the association.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray, TrackStatus
from i24_msgs_py.errors import I24Error
from i24_track.assignment import sparse_assignment
from i24_track.kalman import KalmanBank, KalmanParams
from i24_track.nms import nms
from i24_track.step import Step
from i24_track.trackers import births
from i24_track.trackers.config import TrackerConfig
from i24_track.trackers.gating import gated_costs
from i24_track.trajectories import Trajectory, TrajectoryLog

__all__ = ["KalmanTracker", "fuse_boxes"]

_NS = 1e9
_EMPTY = np.zeros(0, np.int64)
_PER_TRACK = ("track_ids", "segment", "born", "last_seen", "last_step", "stamp", "hits",
              "direction", "cls", "conf")


def fuse_boxes(step: Step, config: TrackerConfig, dropped: dict[str, int]) -> Step:
    """One step's boxes of every camera, cleaned and merged: non-finite, non-positive and
    low-confidence boxes are dropped, overlapping ones merged by state-space NMS; every drop
    is counted by reason in ``dropped``."""
    def drop(reason: str, n: int) -> None:
        if n:
            dropped[reason] = dropped.get(reason, 0) + int(n)

    b = step.boxes
    finite = np.isfinite(b.x) & np.isfinite(b.y) & np.isfinite(b.length)
    sized = (b.length > 0) & (b.width > 0) & (b.height > 0)
    confident = b.confidences >= config.min_confidence
    drop("nonfinite", (~finite).sum())
    drop("bad_size", (finite & ~sized).sum())
    drop("low_confidence", (finite & sized & ~confident).sum())
    good = np.flatnonzero(finite & sized & confident)
    keep = nms(b.x[good], b.y[good], b.length[good], b.width[good], b.direction[good],
               b.confidences[good], config.nms_iou)
    drop("merged_by_nms", len(good) - len(keep))
    return step.select(good[keep])


def _footprints(b: RoadwayBoxesArray, index: np.ndarray) -> births.Footprints:
    return b.x[index], b.y[index], b.length[index], b.width[index], b.direction[index]


def _measurements(b: RoadwayBoxesArray, index: np.ndarray) -> np.ndarray:
    return np.column_stack([b.x[index], b.y[index], b.length[index], b.width[index],
                            b.height[index]])


def _without(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """``np.setdiff1d(a, b)`` for indices in ``[0, n)`` (``a`` sorted and unique), by a
    mask instead of sorting."""
    mask = np.zeros(n, bool)
    mask[a] = True
    mask[b] = False
    return np.flatnonzero(mask)


class KalmanTracker:
    """Tracks in roadway coordinates; ids from the injected ``ids`` iterator.

    ``record``: keep every track's states for :meth:`finish` (offline use); a streaming
    node that only publishes :meth:`update`'s output turns it off and holds no history."""

    def __init__(self, config: TrackerConfig | None = None, kalman: KalmanParams | None = None,
                 ids: Iterator[int] | None = None, record: bool = True) -> None:
        self.config = config or TrackerConfig()
        self.record = record
        # the overlap stage: IoU above the NMS threshold of one vehicle
        self._overlap_config = self.config.replace(
            metric="iou", min_iou=min(self.config.birth_nms_iou + 1e-9, 1.0))
        self._kalman = kalman or KalmanParams()
        self._ids = ids if ids is not None else itertools.count()
        self.reset()

    def reset(self) -> None:
        """Forget every track and count (ids continue from the injected source)."""
        self._forget_tracks()
        self.dropped: dict[str, int] = {}
        self.last_stamp: int | None = None
        self.steps = 0   # steps taken; ``last_step`` of a track matched in this one

    def _forget_tracks(self) -> None:
        self.bank = KalmanBank(self._kalman)
        (self.track_ids, self.segment, self.born, self.last_seen, self.last_step, self.stamp,
         self.hits) = (np.zeros(0, np.int64) for _ in range(7))
        self.direction = np.zeros(0, np.int8)
        self.cls = np.zeros(0, np.uint8)
        self.conf = np.zeros(0, np.float32)
        self.log = TrajectoryLog()   # the recorded states of every track (``record``)

    def _drop(self, reason: str, n: int) -> None:
        if n:
            self.dropped[reason] = self.dropped.get(reason, 0) + int(n)

    def _tracks(self, index: np.ndarray | slice) -> births.Footprints:
        x = self.bank.x[index]
        return x[:, 0], x[:, 1], x[:, 2], x[:, 3], self.direction[index]

    @property
    def _kalman_motion(self) -> bool:
        return self.config.motion == "kalman"

    # -- steps --------------------------------------------------------------------------
    def fuse(self, step: Step) -> Step:
        """Drop non-finite, non-positive or low-confidence boxes; merge cameras (NMS)."""
        return fuse_boxes(step, self.config, self.dropped)

    def associate(self, tracks: np.ndarray, step: Step, dets: np.ndarray,
                  overlap: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Match track indices to box indices with the configured metric and solver, each
        track predicted to each box's stamp (``overlap``: by IoU > ``birth_nms_iou``)."""
        if len(tracks) == 0 or len(dets) == 0:
            return _EMPTY, _EMPTY
        cfg = self._overlap_config if overlap else self.config
        ahead = (step.stamp_ns - self.stamp[tracks]) / _NS     # tracks are at their stamps
        x, y, length, width, direction = self._tracks(tracks)
        speed = self.bank.x[tracks, 5] if self._kalman_motion else np.zeros(len(tracks))
        i, j, cost = gated_costs(
            (x + speed * ahead, y, length, width, direction), _footprints(step.boxes, dets),
            cfg.metric, cfg.max_distance_ft, cfg.min_iou, speed, step.lag_s()[dets])
        r, c = sparse_assignment(i, j, cost, len(tracks), len(dets), cfg.solver)
        return tracks[r], dets[c]

    def match(self, step: Step) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(matched tracks, their boxes, boxes left to start tracks)."""
        b, cfg = step.boxes, self.config
        n_t, n_b = len(self.hits), len(b)
        confirmed = np.flatnonzero(self.hits >= cfg.min_hits)
        tentative = np.flatnonzero(self.hits < cfg.min_hits)
        every = np.arange(n_b)
        if cfg.association == "byte":
            high = np.flatnonzero(b.confidences >= cfg.high)
            low = np.flatnonzero((b.confidences < cfg.high) & (b.confidences > cfg.low))
            t1, d1 = self.associate(confirmed, step, high)
            # low boxes only continue tracks that were tracked (matched) in the last step,
            # as ByteTrack's r_tracked_stracks: a lost track is not revived by a weak box
            tracked = confirmed[self.last_step[confirmed] == self.steps - 1]
            t2, d2 = self.associate(_without(tracked, t1, n_t), step, low)
            left_high = _without(high, d1, n_b)
            t3, d3 = self.associate(tentative, step, left_high)
            left_high = _without(left_high, d3, n_b)
            t4, d4 = self.associate(_without(confirmed, np.concatenate([t1, t2]), n_t), step,
                                    left_high if cfg.overlap_match else _EMPTY, overlap=True)
            return (np.concatenate([t1, t2, t3, t4]), np.concatenate([d1, d2, d3, d4]),
                    _without(left_high, d4, n_b))
        t1, d1 = self.associate(confirmed, step, every)
        t2, d2 = self.associate(tentative, step, _without(every, d1, n_b))
        matched_d = np.concatenate([d1, d2])
        return np.concatenate([t1, t2]), matched_d, _without(every, matched_d, n_b)

    def apply(self, t: np.ndarray, d: np.ndarray, step: Step) -> None:
        """Tracks ``t`` predicted to their boxes' stamps and updated with boxes ``d`` (or
        given the box, ``motion: none``); their states are recorded."""
        b, at = step.boxes, step.box_stamps_ns[d]
        meas = _measurements(b, d)
        if self._kalman_motion:
            dt = (at - self.stamp[t]) / _NS
            if dt.any():   # unsynchronized cameras: each track to its box's stamp
                self.bank.predict(dt, t)
            self.bank.update(t, meas)
        else:
            self.bank.x[t, :5] = meas
        self.stamp[t] = at
        self.last_seen[t] = at
        self.last_step[t] = self.steps
        self.hits[t] += 1
        self.cls[t] = b.classes[d]
        self.conf[t] = b.confidences[d]
        self._record(t)

    def birth_candidates(self, step: Step, dets: np.ndarray) -> np.ndarray:
        """The unmatched boxes that start tracks: confident enough (byte: ``high +
        birth_margin``), not explained by a live track."""
        cfg, b = self.config, step.boxes
        threshold = cfg.high + cfg.birth_margin if cfg.association == "byte" \
            else cfg.min_confidence
        dets = dets[b.confidences[dets] >= threshold]
        live = np.flatnonzero(self.hits >= cfg.min_hits)
        return dets[~births.explained(_footprints(b, dets), self._tracks(live),
                                      cfg.birth_nms_iou)]

    def spawn(self, step: Step, dets: np.ndarray, ids: np.ndarray | None = None) -> None:
        """New tracks (tentative until ``min_hits``) from boxes ``dets``, with ``ids`` or
        the next ones of the id source."""
        n = len(dets)
        if n == 0:
            return
        b, at = step.boxes, step.box_stamps_ns[dets]
        live = np.flatnonzero(self.hits >= self.config.min_hits)
        speed = births.speed_prior(_footprints(b, dets), self._tracks(live),
                                   self.bank.x[live, 5], self.config.speed_prior_radius_ft,
                                   self._kalman.mean_speed)
        self.bank.spawn(_measurements(b, dets), speed, b.classes[dets])
        if ids is None:
            ids = np.fromiter(itertools.islice(self._ids, n), np.int64, n)
        first = len(self.track_ids)
        segments = self.log.open(ids, b.direction[dets]) if self.record else np.full(n, -1)
        for name, values in (("track_ids", ids), ("segment", segments), ("born", at),
                             ("last_seen", at),
                             ("last_step", np.full(n, self.steps)), ("stamp", at),
                             ("hits", np.ones(n, np.int64)),
                             ("direction", b.direction[dets]), ("cls", b.classes[dets]),
                             ("conf", b.confidences[dets])):
            setattr(self, name, np.concatenate([getattr(self, name), values]))
        self._record(np.arange(first, first + n))

    def predict(self, stamp_ns: int) -> None:
        """Advance every track to ``stamp_ns`` (the mean stays for ``motion: none``)."""
        dt = np.maximum(stamp_ns - self.stamp, 0) / _NS
        if self._kalman_motion and dt.any():
            self.bank.predict(dt)
        self.stamp = np.full(len(self.stamp), stamp_ns, np.int64)

    def prune(self, stamp: int) -> None:
        """End tracks unmatched for longer than t_max, tentative ones unmatched in this
        step, and duplicates of older tracks (:func:`births.duplicates`)."""
        age = (stamp - self.last_seen) / _NS
        tentative = self.hits < self.config.min_hits
        dead = (age > self.config.max_age_s + 1e-9) | (tentative & (self.last_step < self.steps))
        dead |= births.duplicates(self._tracks(slice(None)), self.born,
                                  self.config.duplicate_iou)
        if self.record:   # confirmed tracks keep their records, tentative ones lose them
            self.log.close(self.segment[dead], ~tentative[dead])
        self.bank.keep(~dead)
        for name in _PER_TRACK:
            setattr(self, name, getattr(self, name)[~dead])

    # -- API ----------------------------------------------------------------------------
    def update(self, boxes: RoadwayBoxesArray | Step) -> TracksArray:
        """One step: every camera's boxes of one time (a container stamped
        ``boxes.stamp_ns``), or a :class:`Step` whose boxes carry their own stamps.

        A step older than the previous one is refused, and so is any box older than the
        previous step (counted as ``out_of_order``); the caller reorders within its
        latency window.
        """
        step = boxes if isinstance(boxes, Step) else Step.of(boxes)
        stamp = step.stamp_ns
        if self.last_stamp is not None:
            if stamp < self.last_stamp:
                self._drop("out_of_order", len(step))
                return self.current(self.last_stamp)
            late = step.box_stamps_ns < self.last_stamp
            if late.any():
                self._drop("out_of_order", late.sum())
                step = step.select(~late)
        self.last_stamp = stamp
        self.steps += 1
        step = self.fuse(step)
        # everyone to the step's first box stamp: with synchronized cameras, the only predict
        self.predict(int(step.box_stamps_ns.min()) if len(step) else stamp)
        matched_t, matched_d, unmatched = self.match(step)
        self.apply(matched_t, matched_d, step)
        self.spawn(step, self.birth_candidates(step, unmatched))
        self.predict(stamp)
        self.prune(stamp)
        return self.current(stamp)

    def _record(self, index: np.ndarray) -> None:
        """Log tracks' current states (at their own stamps), one array per field."""
        if self.record:
            self.log.append(self.segment[index], self.stamp[index], self.bank.x[index],
                            self.cls[index], self.conf[index])

    def current(self, stamp: int) -> TracksArray:
        """Confirmed tracks (their states at the last step's stamp): CONFIRMED if matched in
        the last step, else LOST (coasting)."""
        sel = np.flatnonzero(self.hits >= self.config.min_hits)
        x = self.bank.x[sel]
        status = np.where(self.last_step[sel] == self.steps, TrackStatus.CONFIRMED,
                          TrackStatus.LOST)
        f32 = np.float32   # the container's dtypes, each column a fresh array
        return TracksArray.trusted(
            stamp_ns=stamp, ids=self.track_ids[sel].astype(np.uint64), x=x[:, 0].copy(),
            y=x[:, 1].astype(f32), length=x[:, 2].astype(f32), width=x[:, 3].astype(f32),
            height=x[:, 4].astype(f32), speed=x[:, 5].astype(f32),
            direction=self.direction[sel].astype(np.int8), classes=self.cls[sel].astype(np.uint8),
            confidences=self.conf[sel].astype(f32), status=status.astype(np.uint8))

    def finish(self) -> list[Trajectory]:
        """End every track: the confirmed ones' trajectories with >= ``min_length`` states,
        by id.  The tracker goes on with no tracks (its counts and ids continue)."""
        if not self.record:
            raise I24Error(f"tracker {self.config.name}: built with record=False, so it kept "
                           "no trajectories to finish")
        self.log.close(self.segment, self.hits >= self.config.min_hits)
        done = self.log.trajectories(self.config.min_length)
        self._forget_tracks()
        return done

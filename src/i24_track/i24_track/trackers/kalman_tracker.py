"""The shared processor of SORT, IOUT, KIOU, ByteTrack and the Oracle: one table of tracks
(:class:`~i24_track.trackers.track_table.TrackTable`, the Kalman states among its columns),
the association policies named by :class:`~i24_track.trackers.config.TrackerConfig`
(:mod:`~i24_track.trackers.policies`).

Each :meth:`KalmanTracker.update` runs ``fuse`` (drop bad boxes, state-space NMS),
``predict`` (every track to the step's first box stamp), the cascade's ``match``
(ByteTrack's stages, one stage, or the Oracle's truth), ``apply`` (each matched track
predicted on to its box's stamp and updated), ``coast`` (unmatched tracks take on their
lane's speed), the cascade's ``births`` and ``spawn``, ``predict`` (everyone to the step's
stamp) and ``prune``, the way the seed's baseline code shares one Kalman tracker and swaps
only the association.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray, TracksArray, TrackStatus
from i24_msgs_py.errors import I24Error
from i24_track.kalman import KalmanFilter, KalmanParams
from i24_track.nms import nms
from i24_track.step import Step
from i24_track.trackers import births, traffic
from i24_track.trackers.cascades import Cascade, Matching, box_footprints
from i24_track.trackers.config import TrackerConfig
from i24_track.trackers.policies import CASCADES, COSTS, SOLVERS, CostFn
from i24_track.trackers.track_table import TrackTable
from i24_track.trajectories import Trajectory, TrajectoryLog

__all__ = ["KalmanTracker", "fuse_boxes"]

_NS = 1e9
_EMPTY = np.zeros(0, np.int64)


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


def _measurements(b: RoadwayBoxesArray, index: np.ndarray) -> np.ndarray:
    return np.column_stack([b.x[index], b.y[index], b.length[index], b.width[index],
                            b.height[index]])


class KalmanTracker:
    """Tracks in roadway coordinates; ids from the injected ``ids`` iterator.

    ``record``: keep every track's states for :meth:`finish` (offline use); a streaming
    node that only publishes :meth:`update`'s output turns it off and holds no history.
    ``truth``: TracksArray per stamp, for a cascade that needs it (``oracle``).
    ``kalman``: the filter's noise and class size priors (default: the fitted ones and
    :data:`~i24_msgs_py.classes.MEAN_SIZE_FT`).

    Attributes:
        tracks: the live tracks (:class:`TrackTable`).  log: their recorded states.
        cascade: the association policy (``config.association``).
    """

    def __init__(self, config: TrackerConfig | None = None, kalman: KalmanParams | None = None,
                 ids: Iterator[int] | None = None, record: bool = True, *,
                 truth: Iterable[TracksArray] | None = None) -> None:
        self.config = cfg = config or TrackerConfig()
        self.record = record
        where = f"tracker {cfg.name}: "
        self._cost: CostFn = COSTS.get(cfg.metric, where)
        self._solve = SOLVERS.get(cfg.solver, where)
        self.cascade: Cascade = CASCADES.get(cfg.association, where)(cfg, truth)
        self._kalman = kalman or KalmanParams()
        self._filter = KalmanFilter(self._kalman)
        self._ids = ids if ids is not None else itertools.count()
        self.reset()

    def reset(self) -> None:
        """Forget every track and count (ids continue from the injected source)."""
        self._forget_tracks()
        self.dropped: dict[str, int] = {}
        self.last_stamp: int | None = None
        self.steps = 0   # steps taken; ``last_step`` of a track matched in this one

    def _forget_tracks(self) -> None:
        self.tracks = TrackTable.empty()
        self.log = TrajectoryLog()   # the recorded states of every track (``record``)

    @property
    def track_ids(self) -> np.ndarray:
        """(N,) int64 the live tracks' ids."""
        return self.tracks.ids

    def drop(self, reason: str, n: int) -> None:
        """Count ``n`` boxes dropped for ``reason`` (in :attr:`dropped`)."""
        if n:
            self.dropped[reason] = self.dropped.get(reason, 0) + int(n)

    def _footprints(self, index: np.ndarray | slice) -> births.Footprints:
        x = self.tracks.x[index]
        return x[:, 0], x[:, 1], x[:, 2], x[:, 3], self.tracks.direction[index]

    @property
    def _kalman_motion(self) -> bool:
        return self.config.motion == "kalman"

    # -- steps --------------------------------------------------------------------------
    def fuse(self, step: Step) -> Step:
        """Drop non-finite, non-positive or low-confidence boxes; merge cameras (NMS)."""
        return fuse_boxes(step, self.config, self.dropped)

    def associate(self, tracks: np.ndarray, step: Step, dets: np.ndarray,
                  cost: CostFn | None = None, gate: TrackerConfig | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Match track rows to box rows with ``cost`` (default: the preset's) gated by
        ``gate`` (default: the preset) and the preset's solver, each track predicted to
        each box's stamp."""
        if len(tracks) == 0 or len(dets) == 0:
            return _EMPTY, _EMPTY
        tab = self.tracks
        ahead = (step.stamp_ns - tab.stamp[tracks]) / _NS     # tracks are at their stamps
        x, y, length, width, direction = self._footprints(tracks)
        speed = tab.x[tracks, 5] if self._kalman_motion else np.zeros(len(tracks))
        i, j, c = (cost or self._cost)(
            (x + speed * ahead, y, length, width, direction), box_footprints(step.boxes, dets),
            gate or self.config, speed, step.lag_s()[dets])
        r, k = self._solve(i, j, c, len(tracks), len(dets))
        return tracks[r], dets[k]

    def match(self, step: Step) -> Matching:
        """The cascade's matching of the step's boxes to the tracks."""
        return self.cascade.match(self, step)

    def apply(self, t: np.ndarray, d: np.ndarray, step: Step) -> None:
        """Tracks ``t`` predicted to their boxes' stamps and updated with boxes ``d`` (or
        given the box, ``motion: none``); their states are recorded."""
        b, at, tab = step.boxes, step.box_stamps_ns[d], self.tracks
        meas = _measurements(b, d)
        if self._kalman_motion:
            dt = (at - tab.stamp[t]) / _NS
            if dt.any():   # unsynchronized cameras: each track to its box's stamp
                self._filter.predict(tab.x, tab.var, tab.xv, dt, t)
            self._filter.update(tab.x, tab.var, tab.xv, t, meas)
        else:
            tab.x[t, :5] = meas
        tab.stamp[t] = at
        tab.last_seen[t] = at
        tab.last_step[t] = self.steps
        tab.hits[t] += 1
        tab.cls[t] = b.classes[d]
        tab.conf[t] = b.confidences[d]
        self._record(t)

    def coast(self, matched: np.ndarray) -> None:
        """Confirmed tracks not in ``matched`` (this step's updated rows) move their speed
        ``coast_speed_blend`` of the way to their lane's (:func:`traffic.lane_speed` of the
        matched confirmed tracks, bins of ``coast_speed_radius_ft``); without such tracks
        near, a speed stays.  Only the mean moves (the covariance is the filter's)."""
        blend = self.config.coast_speed_blend
        tab = self.tracks
        if blend <= 0 or not self._kalman_motion or len(matched) == len(tab):
            return
        updated = np.zeros(len(tab), bool)
        updated[matched] = True
        confirmed = tab.hits >= self.config.min_hits
        coasting, moving = np.flatnonzero(confirmed & ~updated), np.flatnonzero(
            confirmed & updated)
        if len(coasting) == 0 or len(moving) == 0:
            return
        lane = traffic.lane_speed(self._footprints(coasting), self._footprints(moving),
                                  tab.x[moving, 5], self.config.coast_speed_radius_ft)
        near = np.isfinite(lane)
        rows = coasting[near]
        tab.x[rows, 5] += blend * (lane[near] - tab.x[rows, 5])

    def spawn(self, step: Step, dets: np.ndarray, ids: np.ndarray | None = None) -> None:
        """New tracks (tentative until ``min_hits``) from boxes ``dets``, with ``ids`` or
        the next ones of the id source."""
        n = len(dets)
        if n == 0:
            return
        b, at, tab = step.boxes, step.box_stamps_ns[dets], self.tracks
        live = np.flatnonzero(tab.hits >= self.config.min_hits)
        speed = births.speed_prior(box_footprints(b, dets), self._footprints(live),
                                   tab.x[live, 5], self.config.speed_prior_radius_ft,
                                   self._kalman.mean_speed)
        x, var, xv = self._filter.initial(_measurements(b, dets), speed, b.classes[dets])
        if ids is None:
            ids = np.fromiter(itertools.islice(self._ids, n), np.int64, n)
        segments = self.log.open(ids, b.direction[dets]) if self.record else np.full(n, -1)
        self.tracks = tab.concat(TrackTable.rows(
            ids=ids, segment=segments, born=at, last_seen=at, last_step=np.full(n, self.steps),
            stamp=at, hits=np.ones(n, np.int64), direction=b.direction[dets],
            cls=b.classes[dets], conf=b.confidences[dets], x=x, var=var, xv=xv))
        self._record(np.arange(len(tab), len(tab) + n))

    def predict(self, stamp_ns: int) -> None:
        """Advance every track to ``stamp_ns`` (the mean stays for ``motion: none``)."""
        tab = self.tracks
        dt = np.maximum(stamp_ns - tab.stamp, 0) / _NS
        if self._kalman_motion and dt.any():
            self._filter.predict(tab.x, tab.var, tab.xv, dt)
        tab.stamp[:] = stamp_ns

    def prune(self, stamp: int) -> None:
        """End tracks unmatched for longer than t_max, tentative ones unmatched in this
        step, and duplicates of older tracks (:func:`births.duplicates`)."""
        tab, cfg = self.tracks, self.config
        age = (stamp - tab.last_seen) / _NS
        tentative = tab.hits < cfg.min_hits
        dead = (age > cfg.max_age_s + 1e-9) | (tentative & (tab.last_step < self.steps))
        dead |= births.duplicates(self._footprints(slice(None)), tab.born, cfg.duplicate_iou)
        if self.record:   # confirmed tracks keep their records, tentative ones lose them
            self.log.close(tab.segment[dead], ~tentative[dead])
        self.tracks = tab.select(~dead)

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
                self.drop("out_of_order", len(step))
                return self.current(self.last_stamp)
            late = step.box_stamps_ns < self.last_stamp
            if late.any():
                self.drop("out_of_order", late.sum())
                step = step.select(~late)
        self.last_stamp = stamp
        self.steps += 1
        step = self.fuse(step)
        # everyone to the step's first box stamp: with synchronized cameras, the only predict
        self.predict(int(step.box_stamps_ns.min()) if len(step) else stamp)
        matching = self.match(step)
        self.apply(matching.tracks, matching.boxes, step)
        self.coast(matching.tracks)
        self.spawn(step, *self.cascade.births(self, step, matching))
        self.predict(stamp)
        self.prune(stamp)
        return self.current(stamp)

    def _record(self, index: np.ndarray) -> None:
        """Log tracks' current states (at their own stamps), one array per field."""
        if self.record:
            tab = self.tracks
            self.log.append(tab.segment[index], tab.stamp[index], tab.x[index],
                            tab.cls[index], tab.conf[index])

    def current(self, stamp: int) -> TracksArray:
        """Confirmed tracks (their states at the last step's stamp): CONFIRMED if matched in
        the last step, else LOST (coasting)."""
        tab = self.tracks
        sel = np.flatnonzero(tab.hits >= self.config.min_hits)
        x = tab.x[sel]
        status = np.where(tab.last_step[sel] == self.steps, TrackStatus.CONFIRMED,
                          TrackStatus.LOST)
        f32 = np.float32   # the container's dtypes, each column a fresh array
        return TracksArray.trusted(
            stamp_ns=stamp, ids=tab.ids[sel].astype(np.uint64), x=x[:, 0].copy(),
            y=x[:, 1].astype(f32), length=x[:, 2].astype(f32), width=x[:, 3].astype(f32),
            height=x[:, 4].astype(f32), speed=x[:, 5].astype(f32),
            direction=tab.direction[sel].astype(np.int8), classes=tab.cls[sel].astype(np.uint8),
            confidences=tab.conf[sel].astype(f32), status=status.astype(np.uint8))

    def finish(self) -> list[Trajectory]:
        """End every track: the confirmed ones' trajectories with >= ``min_length`` states,
        by id.  The tracker goes on with no tracks (its counts and ids continue)."""
        if not self.record:
            raise I24Error(f"tracker {self.config.name}: built with record=False, so it kept "
                           "no trajectories to finish")
        self.log.close(self.tracks.segment, self.tracks.hits >= self.config.min_hits)
        done = self.log.trajectories(self.config.min_length)
        self._forget_tracks()
        return done

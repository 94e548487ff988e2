"""Why identities break: every ID switch and fragmentation of a run attributed to a cause.

The events are CLEAR's own (:func:`i24_track.metrics.clear.clear_matches` at the lax IoU,
truth clipped to the scored x range, one median size per track: the seed's protocol), so
the switches counted here are exactly the run's IDSW.  Each event gets the first cause
that holds, in this order:

- ``merge``: the vehicle's previous track went to another vehicle since, or its new track
  comes from another vehicle (a track jumped between neighbours);
- ``gap``: the vehicle went unmatched for more than ``gap_steps`` steps (of the truth's
  10 Hz, tracker output or not) before;
- ``hand_off``: the vehicle is within ``hand_off_ft`` of the edge of a camera's field of
  view of its direction (the calibration's roadway extents): one camera handing over to
  the next;
- ``stop_and_go``: the vehicle is slower than ``slow_ft_s`` (15 mph);
- ``other``.

A fragmentation is a vehicle matched again after at least one effective step unmatched
(TrackEval's count); it carries the same causes, for the track that picks it up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from i24_calib.calibration import Calibration
from i24_msgs_py.arrays import TracksArray
from i24_track.evaluate import LAX_IOU, median_sizes, roadway_sequence
from i24_track.metrics.clear import clear_matches

__all__ = ["CAUSES", "CameraEdges", "SwitchEvents", "WhyConfig", "explain_switches"]

CAUSES = ("merge", "gap", "hand_off", "stop_and_go", "other")


@dataclass(frozen=True)
class WhyConfig:
    """Thresholds of the causes: ``gap_steps`` (effective steps unmatched), ``hand_off_ft``
    (distance to a field-of-view edge), ``slow_ft_s`` (15 mph)."""

    gap_steps: int = 5
    hand_off_ft: float = 50.0
    slow_ft_s: float = 22.0
    iou: float = LAX_IOU


@dataclass(frozen=True)
class CameraEdges:
    """The x of every camera-side's field-of-view edges (ft), its name and direction."""

    x: np.ndarray          # (E,) float64
    direction: np.ndarray  # (E,) int8 +1 EB / -1 WB
    side: np.ndarray       # (E,) object camera-side names

    @classmethod
    def none(cls) -> CameraEdges:
        """No cameras known: no event is a hand-off."""
        return cls(np.zeros(0), np.zeros(0, np.int8), np.zeros(0, object))

    @classmethod
    def from_calibration(cls, cal: Calibration) -> CameraEdges:
        rows = [(edge, s.direction, name) for name, s in cal.sides.items()
                if s.extent is not None for edge in s.extent[:2]]
        x, d, n = zip(*rows, strict=True) if rows else ((), (), ())
        return cls(np.asarray(x, np.float64), np.asarray(d, np.int8), np.asarray(n, object))

    def nearest(self, x: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance ft, camera-side) of each point's nearest edge of its direction
        (inf and "" without one)."""
        if not len(self.x):
            return np.full(len(x), np.inf), np.full(len(x), "", object)
        d = np.abs(x[:, None] - self.x[None, :])
        d[direction[:, None] != self.direction[None, :]] = np.inf
        k = np.argmin(d, axis=1)
        dist = d[np.arange(len(x)), k]
        return dist, np.where(np.isfinite(dist), self.side[k], "")


@dataclass(frozen=True)
class SwitchEvents:
    """The run's identity events, one row each.

    Attributes:
        switch: (E,) bool an ID switch (matched to another track than last time).
        fragment: (E,) bool a fragmentation (matched again after unmatched steps); an
            event may be both.
        cause: (E,) object, one of :data:`CAUSES`.
        stamp_ns: (E,) int64.  truth_id: (E,) int64 (the truth's ids).
        x, speed: (E,) float64 ft, ft/s of the truth vehicle.
        side: (E,) object the nearest camera-side edge ("" without a calibration).
    """

    switch: np.ndarray
    fragment: np.ndarray
    cause: np.ndarray
    stamp_ns: np.ndarray
    truth_id: np.ndarray
    x: np.ndarray
    speed: np.ndarray
    side: np.ndarray

    def _of(self, kind: str) -> np.ndarray:
        if kind not in ("switch", "fragment"):
            raise ValueError(f"kind: 'switch' or 'fragment', got {kind!r}")
        return self.switch if kind == "switch" else self.fragment

    def counts(self, kind: str) -> dict[str, int]:
        """Events of ``kind`` (``switch`` or ``fragment``) per cause (every cause listed)."""
        sel = self.cause[self._of(kind)]
        return {c: int(np.sum(sel == c)) for c in CAUSES}

    def by_side(self, kind: str = "switch", top: int = 10) -> list[tuple[str, int]]:
        """The camera-sides with the most ``hand_off`` events of ``kind``."""
        sel = self.side[self._of(kind) & (self.cause == "hand_off")]
        names, n = np.unique(sel.astype(str), return_counts=True)
        order = np.argsort(-n, kind="stable")[:top]
        return [(str(names[k]), int(n[k])) for k in order]


def explain_switches(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                     x_range: tuple[float, float], edges: CameraEdges | None = None,
                     config: WhyConfig = WhyConfig()) -> SwitchEvents:
    """Every ID switch and fragmentation of ``tracks`` against ``truth`` (frames in stamp
    order), with its cause."""
    tracks = median_sizes(list(tracks))
    seq = roadway_sequence(truth, tracks, x_range)
    lo, hi = x_range
    n_g, n_t = seq.num_gt_ids, seq.num_tracker_ids
    prev_id = np.full(n_g, -1)               # last tracker matched to each truth id
    last_eff = np.full(n_g, -1)              # effective step of that match
    last_step = np.full(n_g, -1)             # and its step
    owner = np.full(n_t, -1)                 # last truth id each tracker id was matched to
    owner_eff = np.full(n_t, -1)             # and when
    rows: list[tuple] = []
    eff = -1
    for step, m_gt, m_tr, _ in clear_matches(seq, config.iou):
        eff += 1
        frame = truth[step]
        inside = np.flatnonzero((frame.x >= lo) & (frame.x <= hi))
        row = inside[_positions(seq.gt_ids[step], m_gt)]     # the truth rows matched
        before = prev_id[m_gt]
        switch = (before >= 0) & (m_tr != before)
        fragment = (last_eff[m_gt] >= 0) & (last_eff[m_gt] < eff - 1)
        event = switch | fragment
        if np.any(event):
            g, r = m_gt[event], row[event]
            old = np.maximum(before[event], 0)
            now = np.full(n_t, -1)
            now[m_tr] = m_gt
            new = m_tr[event]
            merged = ((before[event] >= 0) & (
                ((owner[old] != g) & (owner_eff[old] > last_eff[g]))
                | ((now[old] >= 0) & (now[old] != g)))) | ((owner[new] >= 0) & (owner[new] != g))
            gap = step - last_step[g] - 1 > config.gap_steps
            x, v, d = frame.x[r], frame.speed[r], frame.direction[r]
            dist, side = (edges or CameraEdges.none()).nearest(x, d)
            cause = np.select([merged, gap, dist <= config.hand_off_ft,
                               np.abs(v) < config.slow_ft_s], list(CAUSES[:4]), "other")
            rows.extend(zip(switch[event], fragment[event], cause, np.full(len(g), frame.stamp_ns),
                            frame.ids[r], x, v, side, strict=True))
        prev_id[m_gt], last_eff[m_gt], last_step[m_gt] = m_tr, eff, step
        owner[m_tr], owner_eff[m_tr] = m_gt, eff
    return _events(rows)


def _positions(ids: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Where each of ``wanted`` is in ``ids`` (distinct; every one present)."""
    order = np.argsort(ids, kind="stable")
    return order[np.searchsorted(ids[order], wanted)]


def _events(rows: list[tuple]) -> SwitchEvents:
    if not rows:
        empty = np.zeros(0)
        return SwitchEvents(np.zeros(0, bool), np.zeros(0, bool), np.zeros(0, object),
                            empty.astype(np.int64), empty.astype(np.int64), empty, empty,
                            np.zeros(0, object))
    sw, fr, cause, stamp, ids, x, v, side = (np.asarray(c) for c in zip(*rows, strict=True))
    return SwitchEvents(sw.astype(bool), fr.astype(bool), cause.astype(object),
                        stamp.astype(np.int64),
                        ids.astype(np.int64), x.astype(np.float64), v.astype(np.float64),
                        side.astype(object))

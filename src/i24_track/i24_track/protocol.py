"""The seed's evaluation protocol against GPS (App. 6.1), one named step per rule.

1. :func:`scored_range`: only the time range where both the truth and the detections exist;
2. :func:`eval_grid`: fixed 0.1 s evaluation instants (``f_eval`` = 10 Hz, Table 3);
3. :func:`interpolate_frames`: every truth trajectory and every tracklet linearly
   interpolated at each instant of its own first-to-last span (GPS and cameras sample at
   different times; GPS gaps of ~1 s, the "sawtooth" of App. 8, are bridged);
4. :func:`clip_x`: truth clipped to x in [0, 23000] ft, where the network sees it;
5. one median l, w, h per tracklet (:func:`i24_track.evaluate.median_sizes`);
6. :func:`drop_unlabeled`: GPS covers an instrumented fleet, not every vehicle, so a
   tracker state that overlaps no truth vehicle at an instant is unlabeled, not a false
   positive (the benchmark's metrics are recall-oriented);
7. lax IoU 0.1 with Hungarian matching for CLEAR / identity, HOTA over alpha 0.05..0.95
   (:func:`i24_track.evaluate.evaluate_tracks`), and the per-GPS-object figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.detection_eval import LAX_IOU
from i24_track.evaluate import TrackScores, evaluate_tracks, median_sizes, roadway_sequence
from i24_track.iou import intervals, pairwise_iou_sparse
from i24_track.state_table import frames_from_table, states_by_track

__all__ = [
    "SEED_X_RANGE_FT",
    "GpsProtocol",
    "clip_x",
    "drop_unlabeled",
    "eval_grid",
    "frames_time_range",
    "interpolate_frames",
    "labeled",
    "prepare",
    "score_gps",
    "scored_range",
    "scoring_x_range",
]

#: App. 6.1: "each GPS trajectory is clipped in the X-range [0, 23000]".
SEED_X_RANGE_FT = (0.0, 23_000.0)
_NS = 1_000_000_000
_INTERPOLATED = ("x", "y", "speed")


@dataclass(frozen=True)
class GpsProtocol:
    """Settings of the protocol (defaults: the seed's).

    Attributes:
        step_s: evaluation interval, s (0.1: 10 Hz).
        x_range: truth kept where its x lies in [lo, hi] ft.
        iou: lax IoU of CLEAR / identity matching.
        median_size: one median l, w, h per tracklet.
        unlabeled: drop tracker states overlapping no truth vehicle (sparse GPS truth).
    """

    step_s: float = 0.1
    x_range: tuple[float, float] = SEED_X_RANGE_FT
    iou: float = LAX_IOU
    median_size: bool = True
    unlabeled: bool = True

    def __post_init__(self) -> None:
        if not 0.0 < self.step_s <= 10.0:
            raise I24Error(f"evaluation step must be in (0, 10] s, got {self.step_s}")
        lo, hi = self.x_range
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise I24Error(f"x range must be finite with lo < hi, got {self.x_range}")
        if not 0.0 < self.iou < 1.0:
            raise I24Error(f"IoU threshold must be in (0, 1), got {self.iou}")


def frames_time_range(frames: Sequence[TracksArray]) -> tuple[int, int] | None:
    """First and last stamp (ns) of the frames that hold anything, or None."""
    stamps = [f.stamp_ns for f in frames if len(f)]
    return (min(stamps), max(stamps)) if stamps else None


def scored_range(truth: tuple[int, int], detections: tuple[int, int]) -> tuple[int, int]:
    """Rule 1: the intersection of the truth's and the detections' time ranges (ns)."""
    lo, hi = max(truth[0], detections[0]), min(truth[1], detections[1])
    if lo > hi:
        raise I24Error(f"the truth ({truth[0] / _NS:.3f}..{truth[1] / _NS:.3f} s) and the "
                       f"detections ({detections[0] / _NS:.3f}..{detections[1] / _NS:.3f} s) "
                       "do not overlap in time: nothing to score")
    return lo, hi


def eval_grid(lo_ns: int, hi_ns: int, step_s: float = 0.1) -> np.ndarray:
    """Rule 2: the instants (ns, int64) that are multiples of ``step_s`` in [lo, hi]."""
    step = int(round(step_s * _NS))
    first = -(-lo_ns // step) * step
    return np.arange(first, hi_ns + 1, step, dtype=np.int64)


def interpolate_frames(frames: Sequence[TracksArray], grid_ns: np.ndarray
                       ) -> list[TracksArray]:
    """Rule 3: every id's x, y and speed interpolated linearly at the grid instants within its
    own first-to-last stamp; its other fields taken from its last state at or before the
    instant.  One TracksArray per grid instant (empty where nothing is there)."""
    grid = np.asarray(grid_ns, np.int64)
    if not frames or not len(grid):
        return [TracksArray(stamp_ns=int(t)) for t in grid]
    rows = states_by_track(frames)
    ids, stamps = rows["ids"], rows["stamp_ns"]
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    ends = np.r_[starts[1:], len(ids)]
    parts: list[dict[str, np.ndarray]] = []
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):   # per track, not per box
        t = stamps[s:e]
        g0 = int(np.searchsorted(grid, t[0], side="left"))
        g1 = int(np.searchsorted(grid, t[-1], side="right"))
        if g1 <= g0:
            continue
        at = grid[g0:g1]
        held = s + np.clip(np.searchsorted(t, at, side="right") - 1, 0, e - s - 1)
        values = {k: v[held] for k, v in rows.items() if k not in _INTERPOLATED}
        values["stamp_ns"] = at
        tf = (t - t[0]).astype(np.float64)
        af = (at - t[0]).astype(np.float64)
        for k in _INTERPOLATED:
            values[k] = np.interp(af, tf, rows[k][s:e].astype(np.float64))
        parts.append(values)
    if not parts:
        return [TracksArray(stamp_ns=int(t)) for t in grid]
    table = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return frames_from_table(table["stamp_ns"], table, at=grid)


def clip_x(frames: Sequence[TracksArray], x_range: tuple[float, float]) -> list[TracksArray]:
    """Rule 4: only the states whose x lies in [lo, hi] ft."""
    lo, hi = x_range
    return [f.select((f.x >= lo) & (f.x <= hi)) for f in frames]


def _iv(t: TracksArray) -> tuple[np.ndarray, ...]:
    return intervals(t.x, t.y, t.length, t.width, t.direction)


def labeled(truth: TracksArray, tracks: TracksArray) -> TracksArray:
    """Rule 6 at one instant: the tracker states that overlap some truth state (IoU > 0);
    none where the truth holds none."""
    if not len(truth) or not len(tracks):
        return tracks.select(np.zeros(len(tracks), bool))
    _, j, iou = pairwise_iou_sparse(_iv(truth), _iv(tracks))
    keep = np.zeros(len(tracks), bool)
    keep[j[iou > 0]] = True
    return tracks.select(keep)


def drop_unlabeled(truth: Sequence[TracksArray], tracks: Sequence[TracksArray]
                   ) -> list[TracksArray]:
    """Rule 6: per instant, the tracker states that overlap some truth state (IoU > 0)."""
    by_stamp = {g.stamp_ns: g for g in truth}
    return [labeled(by_stamp.get(tr.stamp_ns, TracksArray(stamp_ns=tr.stamp_ns)), tr)
            for tr in tracks]


def scoring_x_range(protocol: GpsProtocol) -> tuple[float, float]:
    """The x range the scores clip both sides to: none where unlabeled states are dropped
    (rule 6 keeps only states overlapping the truth, already clipped by rule 4), else the
    protocol's."""
    return (-np.inf, np.inf) if protocol.unlabeled else protocol.x_range


def prepare(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
            detections_range: tuple[int, int], protocol: GpsProtocol = GpsProtocol()
            ) -> tuple[list[TracksArray], list[TracksArray]]:
    """Rules 1-6: truth and tracks on the evaluation grid, ready to be scored."""
    truth_range = frames_time_range(truth)
    if truth_range is None:
        raise I24Error("the truth holds no state")
    grid = eval_grid(*scored_range(truth_range, detections_range), protocol.step_s)
    gt = clip_x(interpolate_frames(truth, grid), protocol.x_range)
    sized = median_sizes(tracks) if protocol.median_size else list(tracks)
    tr = interpolate_frames([t for t in sized if len(t)], grid)
    if protocol.unlabeled:
        tr = drop_unlabeled(gt, tr)
    return gt, tr


def score_gps(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
              detections_range: tuple[int, int], protocol: GpsProtocol = GpsProtocol()
              ) -> tuple[TrackScores, list[TracksArray], list[TracksArray]]:
    """The whole protocol: scores, and the truth and tracks on the grid (for plots)."""
    gt, tr = prepare(truth, tracks, detections_range, protocol)
    seq = roadway_sequence(gt, tr, scoring_x_range(protocol))
    return evaluate_tracks(seq, protocol.iou), gt, tr

"""The seed's GPS protocol (App. 6.1, :mod:`i24_track.protocol`) streamed from its inputs,
in memory that does not grow with the hour: the same scores as
:func:`~i24_track.protocol.score_gps` on everything loaded (issue #15).

Readings:

1. the truth once: its time range (rule 1) and its long gaps (:class:`BridgeScan`);
2. the tracks once: one median l, w, h per track (rule 5,
   :func:`~i24_track.split_sizes.exact_size_table`) and their long gaps;
3. both again, as often as the metrics ask (:class:`GpsPairs`): resampled onto the 0.1 s grid
   within each trajectory's span (rules 2-3, :func:`~i24_track.grid_resample.resample`), the
   truth clipped to the x range (rule 4), the tracker states overlapping no GPS vehicle
   dropped (rule 6), paired per instant for the metrics (rule 7,
   :func:`~i24_track.evaluate.stream_evaluation`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.evaluate import RoadwayEvaluation, stream_evaluation
from i24_track.grid_resample import DEFAULT_MAX_WAIT_S, Bridges, BridgeScan, resample
from i24_track.metrics.sizes import SizeTable
from i24_track.protocol import (
    GpsProtocol,
    clip_x,
    eval_grid,
    labeled,
    scored_range,
    scoring_x_range,
)
from i24_track.split_sizes import exact_size_table

__all__ = ["SEED_PROTOCOL", "GpsEvaluation", "GpsPairs", "prepare_gps", "stream_score_gps"]

#: A re-readable stream of frames: each call returns a fresh iterator, in stamp order.
Frames = Callable[[], Iterator[TracksArray]]
FramePair = tuple[TracksArray, TracksArray]
#: The seed's settings (App. 6.1).
SEED_PROTOCOL = GpsProtocol()


@dataclass(eq=False)
class GpsPairs:
    """A restartable source of (truth, tracker) frames per grid instant, rules 2-6 applied.

    Attributes:
        truth, tracks: fresh iterators over the frames (tracks: sizes as read).
        grid: (K,) int64 ns, the evaluation instants.
        protocol: the rules' settings.
        bridges: the long gaps of the truth and of the tracks (first readings).
        sizes: one size per track id (None: each state's own).
        names: the truth's and the tracks' bag and topic, for errors.
        steps: instants yielded by the last complete reading.
    """

    truth: Frames
    tracks: Frames
    grid: np.ndarray
    protocol: GpsProtocol
    bridges: tuple[Bridges, Bridges]
    sizes: SizeTable | None
    names: tuple[str, str]
    max_wait_s: float = DEFAULT_MAX_WAIT_S
    steps: int = field(default=0, init=False)

    def _sized(self) -> Iterator[TracksArray]:
        table = self.sizes
        return self.tracks() if table is None else (table.apply(f) for f in self.tracks())

    def __call__(self) -> Iterator[FramePair]:
        x_range = self.protocol.x_range
        gt_stream = resample(self.truth(), self.grid, self.bridges[0], self.names[0],
                             self.max_wait_s)
        tr_stream = resample(self._sized(), self.grid, self.bridges[1], self.names[1],
                             self.max_wait_s)
        steps = 0
        for gt, tr in zip(gt_stream, tr_stream, strict=True):
            gt = clip_x([gt], x_range)[0]                          # rule 4
            if self.protocol.unlabeled:
                tr = labeled(gt, tr)                                # rule 6
            steps += 1
            yield gt, tr
        self.steps = steps


def _scan(frames: Iterator[TracksArray], name: str, max_wait_s: float
          ) -> tuple[tuple[int, int] | None, Bridges]:
    """One reading of the truth: its time range (frames holding a state; None: none does)
    and its long gaps."""
    scan = BridgeScan(name, max_wait_s)
    for frame in frames:
        scan.add(frame)
    bridges = scan.result()
    return scan.range, bridges


def _track_tables(tracks: Frames, protocol: GpsProtocol, name: str, max_wait_s: float
                  ) -> tuple[SizeTable | None, Bridges]:
    """One reading of the tracks: median sizes (exact, see :mod:`i24_track.split_sizes`)
    and long gaps."""
    scan = BridgeScan(name, max_wait_s)
    if not protocol.median_size:
        for frame in tracks():
            scan.add(frame)
        return None, scan.result()
    return exact_size_table(tracks, scan.add), scan.result()


def prepare_gps(truth: Frames, tracks: Frames, detections_range: tuple[int, int],
                protocol: GpsProtocol = SEED_PROTOCOL,
                names: tuple[str, str] = ("truth", "tracks"),
                max_wait_s: float = DEFAULT_MAX_WAIT_S) -> GpsPairs:
    """Readings 1 and 2 (see the module docstring); the pairs to score.

    Raises:
        I24Error: the truth holds no state, or does not overlap the detections in time
            (:func:`~i24_track.protocol.scored_range`); frames out of stamp order.
    """
    truth_range, truth_bridges = _scan(truth(), names[0], max_wait_s)
    if truth_range is None:
        raise I24Error(f"{names[0]}: the truth holds no state")
    grid = eval_grid(*scored_range(truth_range, detections_range), protocol.step_s)
    sizes, track_bridges = _track_tables(tracks, protocol, names[1], max_wait_s)
    return GpsPairs(truth, tracks, grid, protocol, (truth_bridges, track_bridges), sizes,
                    names, max_wait_s)


@dataclass(frozen=True, eq=False)
class GpsEvaluation:
    """A streamed GPS evaluation: the scores and errors, the instants scored, and (where
    asked for, for plots) the truth and tracker frames on the grid."""

    evaluation: RoadwayEvaluation
    steps: int
    truth: list[TracksArray]
    tracks: list[TracksArray]


def stream_score_gps(truth: Frames, tracks: Frames, detections_range: tuple[int, int],
                     protocol: GpsProtocol = SEED_PROTOCOL,
                     names: tuple[str, str] = ("truth", "tracks"), per_vehicle: bool = False,
                     keep_frames: bool = False, max_wait_s: float = DEFAULT_MAX_WAIT_S
                     ) -> GpsEvaluation:
    """``score_gps`` of the frames (and the trajectory errors of i24-eval: truth already
    clipped, every kept tracker state a candidate), streamed.

    Args:
        truth, tracks: called for fresh iterators over the GPS truth and the tracker frames,
            each in stamp order; read 2 and 2-3 times (3-4 where the metrics re-read).
        keep_frames: also return the frames on the grid (memory grows with the run).
    """
    pairs = prepare_gps(truth, tracks, detections_range, protocol, names, max_wait_s)
    kept: tuple[list[TracksArray], list[TracksArray]] = ([], [])
    readings = [0]

    def source() -> Iterator[FramePair]:
        readings[0] += 1
        if not (keep_frames and readings[0] == 1):
            return pairs()
        return _tapped_pairs(pairs(), kept)

    ev = stream_evaluation(source, scoring_x_range(protocol), protocol.iou,
                           per_vehicle=per_vehicle)
    return GpsEvaluation(ev, pairs.steps, *kept)


def _tapped_pairs(pairs: Iterator[FramePair],
                  into: tuple[list[TracksArray], list[TracksArray]]) -> Iterator[FramePair]:
    for gt, tr in pairs:
        into[0].append(gt)
        into[1].append(tr)
        yield gt, tr

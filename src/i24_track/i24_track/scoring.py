"""The one scoring protocol of every CLI and benchmark: tracks against truth, from bags.

``i24-eval``, ``i24-bench-trackers`` and the benchmarks all call :func:`score_bags`, so a
tracker's numbers do not depend on which tool printed them.  Both inputs are streamed from
their bags (memory bounded by the evaluator's, not by the run):

- exact truth (``truth``): the seed's App. 6.1 rule 1, the truth's stamps within the
  detections' time range, then one median size per track (rule 3; ``median_size``), then
  HOTA / CLEAR / IDF1 at the lax IoU 0.1 (:func:`i24_track.evaluate.stream_evaluation`);
- GPS truth (``gps``): the whole App. 6.1 protocol (0.1 s grid, interpolation, unlabeled
  states not scored; :func:`i24_track.gps_stream.stream_score_gps`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import TRACKS_TOPIC, TRUTH_TOPIC
from i24_track.eval_stream import stream_frames
from i24_track.evaluate import RoadwayEvaluation, TrackScores, stream_evaluation
from i24_track.gps_stream import stream_score_gps
from i24_track.protocol import GpsProtocol
from i24_track.scored_pairs import ScoredPairs
from i24_track.split_sizes import exact_size_table

__all__ = ["BagScores", "ScoreOptions", "score_bags", "score_frames"]

#: called for a fresh iterator over a bag's frames, in stamp order
TrackFrames = Callable[[], Iterator[TracksArray]]


@dataclass(frozen=True)
class ScoreOptions:
    """How the tracks bag is read and scored.

    Attributes:
        gps: the truth bag's topic holds GPS truth (the App. 6.1 grid protocol) instead
            of the exact truth on ``TRUTH_TOPIC``.
        truth_topic: the truth's topic (GPS: the one ``gps_topic_or_truth`` names).
        median_size: one median size per track (App. 6.1 rule 3).
        per_vehicle: keep each truth vehicle's error rows (for plots).
        keep_frames: (GPS) also keep the frames on the grid (for the time-space plot).
        allow_truncated: score a tracks bag that was cut short.
        drop_nonfinite: drop tracker states with NaN / inf fields (counted).
    """

    gps: bool = False
    truth_topic: str = TRUTH_TOPIC
    median_size: bool = True
    per_vehicle: bool = False
    keep_frames: bool = False
    allow_truncated: bool = False
    drop_nonfinite: bool = False


@dataclass(frozen=True)
class BagScores:
    """One scored run: the evaluation, the steps scored, the scored time range (ns, exact
    truth), what reading the tracks reported (``report``: ``dropped_nonfinite``,
    ``problems``) and, with ``keep_frames`` (GPS), the frames on the grid."""

    evaluation: RoadwayEvaluation
    steps: int
    span: tuple[int, int] | None
    report: dict[str, object]
    truth_frames: list[TracksArray]
    track_frames: list[TracksArray]

    @property
    def dropped_nonfinite(self) -> int:
        """Tracker states dropped for NaN / inf fields."""
        value = self.report.get("dropped_nonfinite", 0)
        return value if isinstance(value, int) else 0

    @property
    def problems(self) -> tuple[str, ...]:
        """What was wrong with a truncated tracks bag (empty: it was whole)."""
        value = self.report.get("problems", ())
        return tuple(map(str, value)) if isinstance(value, (list, tuple)) else ()


def score_bags(tracks_bag: Path, truth_bag: Path, det_range: tuple[int, int],
               x_range: tuple[float, float], options: ScoreOptions = ScoreOptions()
               ) -> BagScores:
    """Score the tracks in ``tracks_bag`` against the truth in ``truth_bag``, in the
    detections' time range ``det_range`` (ns) and the roadway span ``x_range`` (ft)."""
    report: dict[str, object] = {}

    def tracks() -> Iterator[TracksArray]:
        return stream_frames(tracks_bag, TRACKS_TOPIC, allow_truncated=options.allow_truncated,
                             drop_nonfinite=options.drop_nonfinite, report=report)

    if options.gps:
        return _score_gps(tracks, tracks_bag, truth_bag, det_range, x_range, options, report)

    def truth() -> Iterator[TracksArray]:
        return stream_frames(truth_bag, options.truth_topic, check=False)

    return _score_truth(tracks, truth, f"{truth_bag}", det_range, x_range, options, report)


def score_frames(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                 det_range: tuple[int, int], x_range: tuple[float, float],
                 median_size: bool = True) -> TrackScores:
    """:func:`score_bags`' exact-truth protocol on frames in memory (the benchmarks' runs
    that never reach a bag): the same pairing, range and sizes, so the same numbers."""
    options = ScoreOptions(median_size=median_size)
    run = _score_truth(lambda: iter(tracks), lambda: iter(truth), "truth", det_range,
                       x_range, options, {})
    return run.evaluation.scores


def _score_truth(tracks: TrackFrames, truth: TrackFrames, name: str,
                 det_range: tuple[int, int], x_range: tuple[float, float],
                 options: ScoreOptions, report: dict[str, object]) -> BagScores:
    """Exact truth: one pass for the median sizes, then the evaluator's."""
    pairs = ScoredPairs(truth, tracks, det_range, f"{name}: no truth on {options.truth_topic}")
    steps = [0]

    def counted() -> Iterator[tuple[TracksArray, TracksArray | None]]:
        steps[0] = 0
        for pair in pairs():
            steps[0] += 1
            yield pair

    sizes = exact_size_table(tracks) if options.median_size else None
    ev = stream_evaluation(counted, x_range, per_vehicle=options.per_vehicle,
                           tracker_sizes=sizes)
    if pairs.span is None:           # set by every complete reading
        raise I24Error(f"{name}: the evaluation ended before the truth did")
    return BagScores(ev, steps[0], pairs.span, report, [], [])


def _score_gps(tracks: TrackFrames, tracks_bag: Path, truth_bag: Path, det_range: tuple[int, int],
               x_range: tuple[float, float], options: ScoreOptions,
               report: dict[str, object]) -> BagScores:
    """GPS truth with the App. 6.1 protocol (the truth bag must be whole)."""

    def truth() -> Iterator[TracksArray]:
        seen: dict[str, object] = {}
        yield from stream_frames(truth_bag, options.truth_topic, check=False,
                                 allow_truncated=True, report=seen)
        problems = seen.get("problems") or ()
        if problems:
            raise I24Error(f"{problems[0]}; the truth must be whole")   # type: ignore[index]

    protocol = GpsProtocol(x_range=x_range, median_size=options.median_size)
    names = (f"{truth_bag}: {options.truth_topic}", f"{tracks_bag}: {TRACKS_TOPIC}")
    gps = stream_score_gps(truth, tracks, det_range, protocol, names,
                           per_vehicle=options.per_vehicle, keep_frames=options.keep_frames)
    return BagScores(gps.evaluation, gps.steps, None, report, gps.truth, gps.tracks)


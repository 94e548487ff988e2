"""Truth and tracker frames paired by stamp within the scored range (App. 6.1 rule 1), the
truth's own time range found while pairing rather than by a pass of its own (an hour of
truth is seconds to read).

The scored range is ``[max(truth_lo, det_lo), min(truth_hi, det_hi)]``, ``truth_lo`` and
``truth_hi`` the first and last stamps of truth frames holding a state.  In stamp order a
frame is after ``truth_lo`` once a non-empty truth frame has been seen; whether an empty one
is before ``truth_hi`` is known at the next non-empty frame, so empty truth frames wait
(a stamp each, no state) and are dropped if none follows.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.eval_stream import join_by_stamp
from i24_track.protocol import scored_range

__all__ = ["ScoredPairs", "first_state_stamp"]

Frames = Callable[[], Iterator[TracksArray]]
FramePair = tuple[TracksArray, TracksArray | None]


def first_state_stamp(frames: Iterator[TracksArray]) -> int | None:
    """Stamp (ns) of the first frame holding a state, read no further (None: none does);
    the check a truth bag passes before anything else is read."""
    for frame in frames:
        if len(frame):
            return int(frame.stamp_ns)
    return None


@dataclass(eq=False)
class ScoredPairs:
    """A restartable source of (truth frame, tracker frame of its stamp or None) over the
    scored range, as :func:`~i24_track.eval_stream.frame_pairs` given that range.

    Call it for a fresh iterator; at the end of each iteration :attr:`span` holds the scored
    range (ns), or the iteration raises :class:`I24Error` where there is none (no truth state,
    or truth and detections apart in time: the errors of
    :func:`~i24_track.protocol.scored_range`).

    Attributes:
        truth, tracks: called for fresh iterators over the frames, each in stamp order.
        detections_range: (first, last) stamp ns of the detections.
        no_truth: the error where the truth holds no state.
    """

    truth: Frames
    tracks: Frames
    detections_range: tuple[int, int]
    no_truth: str = "no truth state"
    span: tuple[int, int] | None = None

    def __call__(self) -> Iterator[FramePair]:
        return self._pairs()

    def _pairs(self) -> Iterator[FramePair]:
        bounds: list[int] = []                 # the first and last truth state's stamps
        yield from join_by_stamp(self._scored_truth(bounds), self.tracks())
        if not bounds:
            raise I24Error(self.no_truth)
        self.span = scored_range((bounds[0], bounds[-1]), self.detections_range)

    def _scored_truth(self, bounds: list[int]) -> Iterator[TracksArray]:
        """The truth frames in the scored range, in order; ``bounds`` gets the first and
        last stamps of frames holding a state."""
        d_lo, d_hi = self.detections_range
        waiting: list[TracksArray] = []        # empty truth frames, maybe after truth_hi
        for gt in self.truth():
            inside = d_lo <= gt.stamp_ns <= d_hi
            if not len(gt):
                if bounds and inside:
                    waiting.append(gt)
                continue
            if bounds:
                bounds[1:] = [gt.stamp_ns]
            else:
                bounds.append(gt.stamp_ns)
            yield from (*waiting, gt) if inside else waiting
            waiting = []

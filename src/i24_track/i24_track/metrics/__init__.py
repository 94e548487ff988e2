"""Tracking metrics on a similarity-scored sequence: HOTA, CLEAR MOT, identity (IDF1).

Each metric takes an :class:`~i24_track.metrics.sequence.EvalSequence` (per-timestep ids and
similarity matrices, as TrackEval's metric classes do), so any similarity plugs in: image IoU
for MOTChallenge files, bird's-eye roadway IoU for the I-24 benchmark.
:func:`~i24_track.metrics.streaming.evaluate_stream` computes them all from batches of steps
(:class:`~i24_track.metrics.step_batch.StepBatch`) read from a re-iterable source, in memory
that does not grow with the number of steps (:mod:`i24_track.metrics.roadway`: from frames).
"""

from i24_track.metrics.clear import ClearResult, clear_mot
from i24_track.metrics.hota import ALPHAS, HotaResult, hota
from i24_track.metrics.identity import IdentityResult, identity
from i24_track.metrics.sequence import EvalSequence
from i24_track.metrics.step_batch import StepBatch, sequence_batches
from i24_track.metrics.streaming import StepSource, StreamScores, evaluate_stream

__all__ = ["ALPHAS", "ClearResult", "EvalSequence", "HotaResult", "IdentityResult",
           "StepBatch", "StepSource", "StreamScores", "clear_mot", "evaluate_stream", "hota",
           "identity", "sequence_batches"]

"""Tracking metrics on a similarity-scored sequence: HOTA, CLEAR MOT, identity (IDF1).

Each metric takes an :class:`~i24_track.metrics.sequence.EvalSequence` (per-timestep ids and
similarity matrices, as TrackEval's metric classes do), so any similarity plugs in: image IoU
for MOTChallenge files, bird's-eye roadway IoU for the I-24 benchmark.
"""

from i24_track.metrics.clear import ClearResult, clear_mot
from i24_track.metrics.hota import ALPHAS, HotaResult, hota
from i24_track.metrics.identity import IdentityResult, identity
from i24_track.metrics.sequence import EvalSequence

__all__ = ["ALPHAS", "ClearResult", "EvalSequence", "HotaResult", "IdentityResult",
           "clear_mot", "hota", "identity"]

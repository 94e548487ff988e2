"""Reordering per-camera messages by stamp within a bounded latency window (tracker node).

Boxes arrive per camera, each camera with its own delay.  A stamp is released as soon as
``expected`` messages (one per camera) have arrived for it, or once a message ``window_ns``
newer has arrived, or on flush; every camera's boxes of that stamp are merged into one step.
With ``expected = 0`` the count is learned: the most messages a stamp released by the window
has had, once ``LEARN_STEPS`` stamps went that way (until then, and whenever a camera falls
silent, the window alone decides).  Messages
older than the last released stamp are late: dropped and counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_track.batch import merge_boxes

__all__ = ["LEARN_STEPS", "ReorderBuffer"]

LEARN_STEPS = 10


@dataclass
class ReorderBuffer:
    """Holds messages until their stamp is ``window_ns`` older than the newest one seen."""

    window_ns: int
    expected: int = 0
    pending: dict[int, list[RoadwayBoxesArray]] = field(default_factory=dict)
    newest: int | None = None
    released: int | None = None
    late: int = 0
    _learned: int = 0
    _learned_from: int = 0

    def push(self, boxes: RoadwayBoxesArray) -> list[RoadwayBoxesArray]:
        """Add one message; return the steps now released, oldest first."""
        stamp = int(boxes.stamp_ns)
        if self.released is not None and stamp <= self.released:
            self.late += 1
            return []
        parts = self.pending.setdefault(stamp, [])
        parts.append(boxes)
        self.newest = stamp if self.newest is None else max(self.newest, stamp)
        up_to = self.newest - self.window_ns
        out = self._release(up_to, learn=True)
        need = self.expected or (self._learned if self._learned_from >= LEARN_STEPS else 0)
        while need and self.pending:  # complete stamps at the head: no need to wait
            oldest = min(self.pending)
            if len(self.pending[oldest]) < need:
                break
            out += self._release(oldest)
        return out

    def flush(self) -> list[RoadwayBoxesArray]:
        """Release everything still pending."""
        return self._release(None)

    def _release(self, up_to: int | None, learn: bool = False) -> list[RoadwayBoxesArray]:
        ready = sorted(s for s in self.pending if up_to is None or s <= up_to)
        if learn and ready:
            self._learned = max(self._learned, *(len(self.pending[s]) for s in ready))
            self._learned_from += len(ready)
        out = [merge_boxes(self.pending.pop(s), s) for s in ready]
        if ready:
            self.released = ready[-1]
        return out

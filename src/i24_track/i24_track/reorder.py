"""Reordering per-camera messages by stamp within a bounded latency window (tracker node).

Boxes arrive per camera, each camera with its own delay.  A stamp is released once a message
``window_ns`` newer has arrived (or on flush); every camera's boxes of that stamp are merged
into one step.  Messages older than the last released stamp are late: dropped and counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_track.batch import merge_boxes

__all__ = ["ReorderBuffer"]


@dataclass
class ReorderBuffer:
    """Holds messages until their stamp is ``window_ns`` older than the newest one seen."""

    window_ns: int
    pending: dict[int, list[RoadwayBoxesArray]] = field(default_factory=dict)
    newest: int | None = None
    released: int | None = None
    late: int = 0

    def push(self, boxes: RoadwayBoxesArray) -> list[RoadwayBoxesArray]:
        """Add one message; return the steps now released, oldest first."""
        stamp = int(boxes.stamp_ns)
        if self.released is not None and stamp <= self.released:
            self.late += 1
            return []
        self.pending.setdefault(stamp, []).append(boxes)
        self.newest = stamp if self.newest is None else max(self.newest, stamp)
        return self._release(self.newest - self.window_ns)

    def flush(self) -> list[RoadwayBoxesArray]:
        """Release everything still pending."""
        return self._release(None)

    def _release(self, up_to: int | None) -> list[RoadwayBoxesArray]:
        ready = sorted(s for s in self.pending if up_to is None or s <= up_to)
        out = [merge_boxes(self.pending.pop(s), s) for s in ready]
        if ready:
            self.released = ready[-1]
        return out

"""Reordering per-camera messages into tracker steps within a bounded latency window.

Boxes arrive per camera, each camera with its own delay and, unless the cameras are
synchronized, its own frame clock.  Messages are binned by :func:`~i24_track.step.step_key`
(``step_ns = 0``: equal stamps; else clock-aligned intervals of the tracker's rate).  A bin
is released as a :class:`~i24_track.step.Step` as soon as ``expected`` messages (one per
camera) have arrived for it, or once a message ``window_ns`` newer than the bin's end has
arrived, or on flush.  With ``expected = 0`` the count is learned: the most messages a bin
released by the window has had, once ``LEARN_STEPS`` bins went that way (until then, and
whenever a camera falls silent, the window alone decides).  Messages of a bin already
released are late: dropped and counted, and a bin released by the window with fewer
messages than the expected (or learned) count is counted ``incomplete``: a camera's gap.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_track.step import Step, step_key

__all__ = ["LEARN_STEPS", "ReorderBuffer"]

LEARN_STEPS = 10


@dataclass
class ReorderBuffer:
    """Holds messages until their bin ends ``window_ns`` before the newest stamp seen."""

    window_ns: int
    expected: int = 0
    step_ns: int = 0
    pending: dict[int, list[RoadwayBoxesArray]] = field(default_factory=dict)
    newest: int | None = None
    released: int | None = None
    late: int = 0
    incomplete: int = 0
    _learned: int = 0
    _learned_from: int = 0

    def push(self, boxes: RoadwayBoxesArray) -> list[Step]:
        """Add one message; return the steps now released, oldest first."""
        stamp = int(boxes.stamp_ns)
        key = step_key(stamp, self.step_ns)
        if self.released is not None and key <= self.released:
            self.late += 1
            return []
        self.pending.setdefault(key, []).append(boxes)
        self.newest = stamp if self.newest is None else max(self.newest, stamp)
        # a bin [key, key + step) is over once the newest stamp is window_ns past its end
        up_to = self.newest - self.window_ns - max(self.step_ns - 1, 0)
        out = self._release(up_to, learn=True, need=self._need())
        need = self._need()
        while need and self.pending:  # complete bins at the head: no need to wait
            oldest = min(self.pending)
            if len(self.pending[oldest]) < need:
                break
            out += self._release(oldest)
        return out

    def flush(self) -> list[Step]:
        """Release everything still pending."""
        return self._release(None)

    def _need(self) -> int:
        """Messages a bin waits for (0: the window alone decides)."""
        return self.expected or (self._learned if self._learned_from >= LEARN_STEPS else 0)

    def _release(self, up_to: int | None, learn: bool = False, need: int = 0) -> list[Step]:
        """Release the bins up to ``up_to`` (None: all); those with fewer than ``need``
        messages count as incomplete."""
        ready = sorted(k for k in self.pending if up_to is None or k <= up_to)
        sizes = [len(self.pending[k]) for k in ready]
        self.incomplete += sum(n < need for n in sizes)
        if learn and ready:
            self._learned = max(self._learned, *sizes)
            self._learned_from += len(ready)
        out = [Step.of(self.pending.pop(k)) for k in ready]
        if ready:
            self.released = ready[-1]
        return out

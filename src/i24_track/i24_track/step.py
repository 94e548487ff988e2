"""One tracker step: the boxes of every camera released together, each box with the stamp of
the frame it came from.

Cameras of a freeway network are not synchronized: each has its own frame clock.  A step
groups the messages of a time bin (``step_ns``, the tracker's rate, 0.1 s in the seed's
Table 3), and the tracker predicts every track to each box's own stamp before comparing
them.  With synchronized cameras every box of a step has the step's stamp.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray

__all__ = ["Step", "group_steps", "merge_boxes", "step_key"]

_BOX_FIELDS = [f.name for f in dataclasses.fields(RoadwayBoxesArray) if f.name != "stamp_ns"]


def merge_boxes(parts: Sequence[RoadwayBoxesArray], stamp_ns: int) -> RoadwayBoxesArray:
    """All ``parts``' boxes as one container stamped ``stamp_ns``."""
    if not parts:
        return RoadwayBoxesArray(stamp_ns=stamp_ns)
    return RoadwayBoxesArray(stamp_ns=stamp_ns, **{
        k: np.concatenate([getattr(p, k) for p in parts]) for k in _BOX_FIELDS})


@dataclass(frozen=True, eq=False)
class Step:
    """Boxes of one step and the stamp of each.

    Attributes:
        boxes: every box, merged; ``boxes.stamp_ns`` is the step's stamp, the newest box's.
        box_stamps_ns: (N,) int64 capture stamp of each box (<= the step's stamp).
    """

    boxes: RoadwayBoxesArray
    box_stamps_ns: np.ndarray

    def __post_init__(self) -> None:
        stamps = np.asarray(self.box_stamps_ns, np.int64).reshape(-1)
        if len(stamps) != len(self.boxes):
            raise ValueError(f"Step: {len(stamps)} box stamps for {len(self.boxes)} boxes")
        if len(stamps) and stamps.max() > self.boxes.stamp_ns:
            raise ValueError("Step: a box is newer than the step's stamp")
        stamps.setflags(write=False)
        object.__setattr__(self, "box_stamps_ns", stamps)

    @classmethod
    def trusted(cls, boxes: RoadwayBoxesArray, box_stamps_ns: np.ndarray) -> Step:
        """Internal hot paths only: a step built without validation from stamps already
        (N,) int64, owned by the step, none newer than ``boxes.stamp_ns``."""
        step = object.__new__(cls)
        if box_stamps_ns.flags.writeable:
            box_stamps_ns.setflags(write=False)
        object.__setattr__(step, "boxes", boxes)
        object.__setattr__(step, "box_stamps_ns", box_stamps_ns)
        return step

    @classmethod
    def of(cls, parts: RoadwayBoxesArray | Sequence[RoadwayBoxesArray],
           stamp_ns: int | None = None) -> Step:
        """A step from one container or several (one per camera message); its stamp is
        ``stamp_ns`` or else the newest part's."""
        if isinstance(parts, RoadwayBoxesArray):
            parts = [parts]
        if stamp_ns is None:
            if not parts:
                raise ValueError("Step.of: no parts and no stamp")
            stamp_ns = max(int(p.stamp_ns) for p in parts)
        stamps = np.concatenate([np.full(len(p), int(p.stamp_ns), np.int64) for p in parts]
                                or [np.zeros(0, np.int64)])
        if len(parts) == 1 and parts[0].stamp_ns == stamp_ns:   # nothing to merge
            return cls(parts[0], stamps)
        return cls(merge_boxes(parts, int(stamp_ns)), stamps)

    @property
    def stamp_ns(self) -> int:
        return int(self.boxes.stamp_ns)

    def __len__(self) -> int:
        return len(self.boxes)

    def select(self, index: np.ndarray) -> Step:
        """The step with only the boxes ``index`` (a mask or indices; selections of valid
        columns are valid, so nothing is validated again)."""
        b = self.boxes
        boxes = RoadwayBoxesArray.trusted(stamp_ns=b.stamp_ns, **{
            k: getattr(b, k)[index] for k in _BOX_FIELDS})
        return Step.trusted(boxes, self.box_stamps_ns[index])

    def lag_s(self) -> np.ndarray:
        """(N,) seconds from each box's stamp to the step's (>= 0)."""
        return (self.stamp_ns - self.box_stamps_ns) / 1e9


def step_key(stamp_ns: int, step_ns: int) -> int:
    """The bin of a stamp: itself for ``step_ns = 0``, else the start of its clock-aligned
    ``step_ns`` interval."""
    return int(stamp_ns) if step_ns <= 0 else int(stamp_ns) // step_ns * step_ns


def group_steps(messages: Iterable[RoadwayBoxesArray], step_ns: int = 0) -> list[Step]:
    """Per-camera messages grouped into steps by :func:`step_key` (in stamp order)."""
    bins: dict[int, list[RoadwayBoxesArray]] = {}
    for m in messages:
        bins.setdefault(step_key(m.stamp_ns, step_ns), []).append(m)
    return [Step.of(bins[k]) for k in sorted(bins)]

"""Time-indexed homographies per camera-side, with the fallback order of the homography
service: dynamic (10 s bins) -> static -> reference.  ROS-free core of ``homography_server``."""

from __future__ import annotations

import bisect
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from i24_msgs_py.arrays import Direction, HomographyRecord, HomographySource

if TYPE_CHECKING:
    from i24_calib.calibration import Calibration

__all__ = ["FALLBACK_ORDER", "HomographyStore", "Lookup", "reference_records"]

FALLBACK_ORDER = (HomographySource.DYNAMIC, HomographySource.ONLINE, HomographySource.STATIC,
                  HomographySource.SIFT, HomographySource.REFERENCE)


def reference_records(calibration: Calibration) -> list[HomographyRecord]:
    """A calibration's H / P per side as open-ended ``REFERENCE`` records (the last fallback)."""
    return [HomographyRecord(s.camera_id, Direction(s.direction), s.h, s.p, 0, 0,
                             HomographySource.REFERENCE, s.valid)
            for s in calibration.sides.values()]


@dataclass(frozen=True)
class Lookup:
    """The answer for one (camera, direction, stamp): a record, or why there is none."""

    record: HomographyRecord | None
    reason: str = ""


@dataclass
class HomographyStore:
    """Records by (camera_id, direction) and source, each sorted by ``valid_from_ns``."""

    _series: dict[tuple[str, int, int], list[HomographyRecord]] = field(default_factory=dict)

    @classmethod
    def with_reference(cls, calibration: Calibration, records: Iterable[HomographyRecord] = ()
                       ) -> HomographyStore:
        """A store holding ``calibration``'s reference records, then ``records``."""
        store = cls()
        store.add(reference_records(calibration))
        store.add(records)
        return store

    def add(self, records: Iterable[HomographyRecord]) -> int:
        """Insert records (a record with the same side, source and start replaces the old)."""
        n = 0
        for rec in records:
            key = (rec.camera_id, int(rec.direction), int(rec.source))
            series = self._series.setdefault(key, [])
            starts = [r.valid_from_ns for r in series]
            i = bisect.bisect_left(starts, rec.valid_from_ns)
            if i < len(series) and series[i].valid_from_ns == rec.valid_from_ns:
                series[i] = rec
            else:
                series.insert(i, rec)
            n += 1
        return n

    def records(self) -> list[HomographyRecord]:
        """Every record, by side, source and start."""
        return [r for key in sorted(self._series) for r in self._series[key]]

    @property
    def sides(self) -> list[tuple[str, int]]:
        return sorted({(c, d) for c, d, _ in self._series})

    def lookup(self, camera_id: str, direction: int, stamp_ns: int) -> Lookup:
        """The valid record of the first source in :data:`FALLBACK_ORDER` covering ``stamp``."""
        found_any = False
        for source in FALLBACK_ORDER:
            series = self._series.get((camera_id, int(direction), int(source)))
            if not series:
                continue
            found_any = True
            i = bisect.bisect_right([r.valid_from_ns for r in series], stamp_ns) - 1
            if i >= 0 and series[i].covers(stamp_ns) and series[i].valid:
                return Lookup(series[i])
        side = f"{camera_id} {'EB' if direction > 0 else 'WB'}"
        if not found_any:
            return Lookup(None, f"no homography for {side}")
        return Lookup(None, f"no valid homography for {side} at {stamp_ns} ns (undefined, or "
                            "outside every validity interval)")

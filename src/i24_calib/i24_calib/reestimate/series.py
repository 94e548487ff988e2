"""Homography series as records for the homography service: validity intervals, P from H,
and series bags (``Homography`` messages on ``/i24/homography``)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from i24_calib.calibration import CameraSide
from i24_msgs_py.arrays import Direction, HomographyRecord, HomographySource
from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.topics import HOMOGRAPHY_TOPIC

__all__ = ["nearest_intervals", "p_from_h", "read_series", "records", "write_series"]


def p_from_h(h: np.ndarray, side: CameraSide) -> np.ndarray:
    """(3, 4) P for a re-estimated ``h``: ``inv(h) @ h_ref @ P_ref``.

    ``inv(h) @ h_ref`` is the road plane's image-to-image homography (reference -> now); for a
    camera that turns about its centre it maps every point, so it carries P_ref's vertical
    column along, and columns 0, 1, 3 become exactly ``inv(h)`` (times P_ref's scale)."""
    p = np.linalg.inv(h) @ side.h @ side.p
    return p / np.linalg.norm(p[:, 3]) * np.linalg.norm(side.p[:, 3])


def nearest_intervals(stamps_ns: np.ndarray, start_ns: int) -> list[tuple[int, int]]:
    """``[from, until)`` per sorted stamp so each time gets the nearest stamp's record: the
    first from ``start_ns``, the last open-ended (until = 0)."""
    s = np.asarray(stamps_ns, np.int64)
    if len(s) == 0:
        return []
    mids = (s[:-1] + s[1:]) // 2
    froms = np.concatenate([[min(start_ns, int(s[0]))], mids])
    untils = np.concatenate([mids, [0]])
    return [(int(a), int(b)) for a, b in zip(froms, untils, strict=True)]


def records(side: CameraSide, hs: np.ndarray, intervals: Sequence[tuple[int, int]],
            source: HomographySource) -> list[HomographyRecord]:
    """One record per (3, 3) homography of ``hs`` (T, 3, 3) over its interval."""
    return [HomographyRecord(side.camera_id, Direction(side.direction), h / h[2, 2],
                             p_from_h(h, side), a, b, source, True)
            for h, (a, b) in zip(np.asarray(hs).reshape(-1, 3, 3), intervals, strict=True)]


def write_series(path: str | Path, recs: Iterable[HomographyRecord]) -> int:
    """Write records (sorted by start) as a bag the homography service loads; returns N."""
    recs = sorted(recs, key=lambda r: (r.valid_from_ns, r.camera_id, int(r.direction)))
    with BagWriter(path) as writer:
        for r in recs:
            writer.write(HOMOGRAPHY_TOPIC, max(r.valid_from_ns, 1), r)
    return len(recs)


def read_series(path: str | Path) -> list[HomographyRecord]:
    """The ``Homography`` records of a series bag (or of a scenario bag)."""
    return [r for _, r in BagReader(path).arrays([HOMOGRAPHY_TOPIC])]

"""One size per track (the seed's evaluation protocol, App. 6.1 rule 5): each track's median
length, width and height over the sequence, as a table applied per frame or per batch."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_track.metrics.keyed import DIRECT_IDS

__all__ = ["SIZES", "SizeTable", "group_ids", "group_medians", "median_size_table",
           "sorted_within"]

#: The size fields of a TracksArray.
SIZES = ("length", "width", "height")


@dataclass(frozen=True, eq=False)
class SizeTable:
    """One length, width and height per track id: each its median over the sequence (the
    seed's evaluation protocol, App. 6.1: one size per tracklet).

    Attributes:
        ids: (N,) int64 track ids, sorted.
        length, width, height: (N,) float64 ft.
    """

    ids: np.ndarray
    length: np.ndarray
    width: np.ndarray
    height: np.ndarray

    def __post_init__(self) -> None:
        if not len(self.ids) == len(self.length) == len(self.width) == len(self.height) \
                or np.any(np.diff(self.ids) <= 0):
            raise ValueError("SizeTable: sorted distinct ids, one size of each kind per id")

    def index(self, ids: np.ndarray) -> np.ndarray:
        """(N,) row of each id (uint64 or int64 track ids; each must be in the table)."""
        ids = np.asarray(ids).astype(np.int64)
        k = np.searchsorted(self.ids, ids)
        if len(ids) and (np.any(k >= len(self.ids))
                         or np.any(self.ids[np.minimum(k, len(self.ids) - 1)] != ids)):
            raise ValueError("a track id missing from the size table")
        return k

    def apply(self, frame: TracksArray) -> TracksArray:
        """``frame`` with every track's sizes from the table."""
        if not len(frame):
            return frame
        k = self.index(frame.ids)
        return dataclasses.replace(frame, length=self.length[k], width=self.width[k],
                                   height=self.height[k])

    def columns(self, ids: np.ndarray, names: Iterable[str] = SIZES) -> dict[str, np.ndarray]:
        """The sizes ``names`` of flat states by id, as a TracksArray stores them (float32)."""
        k = self.index(ids)
        return {name: getattr(self, name)[k].astype(np.float32) for name in names}


def group_ids(ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(ids, return_inverse=True)``, by a table when the ids are small."""
    if len(ids) and ids.min() >= 0 and ids.max() < DIRECT_IDS:
        present = np.bincount(ids) > 0
        uniq = np.flatnonzero(present)
        return uniq, (np.cumsum(present) - 1)[ids]
    return np.unique(ids, return_inverse=True)


def _order_bits(values: np.ndarray) -> np.ndarray:
    """(N,) uint64: float32 ``values``' bits mapped so that unsigned order is float order
    (every value finite and non-zero)."""
    bits = values.view(np.uint32)
    return (bits ^ np.where(bits >> 31, np.uint32(0xFFFFFFFF), np.uint32(0x80000000))) \
        .astype(np.uint64)


def _from_order_bits(low: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_order_bits` on (N,) uint32, as float64."""
    return np.where(low >> 31, low ^ np.uint32(0x80000000), ~low).view(np.float32) \
        .astype(np.float64)


def _exact_keys(values: np.ndarray) -> bool:
    """Whether the 64-bit (group, value) keys order ``values`` as a lexsort would (every
    value finite and non-zero: -0.0 == 0.0 and NaN last need the lexsort)."""
    return bool(np.all(np.isfinite(values) & (values != 0)))


def sorted_within(values: np.ndarray, group: np.ndarray) -> np.ndarray:
    """float32 ``values`` sorted by (group, value), as float64: one sort of 64-bit keys
    (group, order-preserving bits of the value) where every value is finite and non-zero
    (else, where -0.0 == 0.0 and NaN last matter, a lexsort)."""
    if not _exact_keys(values):
        return values.astype(np.float64)[np.lexsort((values, group))]
    key = np.sort((group.astype(np.uint64) << np.uint64(32)) | _order_bits(values))
    return _from_order_bits((key & np.uint64(0xFFFFFFFF)).astype(np.uint32))


def group_medians(values: np.ndarray, group: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(U,) float64 median of the float32 ``values`` (N,) of each group 0..U-1 (``group``
    (N,), ``counts`` (U,) > 0 entries each): the mean of the two middle values, equal to
    ``sorted_within`` read at the middles, converting only those back from the sort keys."""
    starts = np.cumsum(counts) - counts
    lo, hi = starts + (counts - 1) // 2, starts + counts // 2
    if not _exact_keys(values):
        ordered = sorted_within(values, group)
        return 0.5 * (ordered[lo] + ordered[hi])
    key = np.sort((group.astype(np.uint64) << np.uint64(32)) | _order_bits(values))
    mask = np.uint64(0xFFFFFFFF)
    return 0.5 * (_from_order_bits((key[lo] & mask).astype(np.uint32))
                  + _from_order_bits((key[hi] & mask).astype(np.uint32)))


def median_size_table(frames: Iterable[TracksArray]) -> SizeTable:
    """Every track's median length, width and height over ``frames`` (read once)."""
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("ids", *SIZES)}
    for f in frames:
        for k, v in parts.items():
            v.append(getattr(f, k))
    ids = np.concatenate([np.zeros(0, np.uint64), *parts["ids"]]).astype(np.int64)
    uniq, inverse = group_ids(ids)
    counts = np.bincount(inverse, minlength=len(uniq))
    medians = {name: group_medians(np.concatenate([np.zeros(0, np.float32), *parts[name]])
                                   .astype(np.float32), inverse, counts) for name in SIZES}
    return SizeTable(uniq.astype(np.int64), **medians)

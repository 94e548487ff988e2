"""Tracker shards: the road split between trackers by direction and x range.

A :class:`Shard` tracks the boxes of one direction (or both) whose centre lies in its core
range ``[x_min_ft, x_max_ft)`` widened by ``overlap_ft`` on each side, and publishes the
tracks whose centre lies in its core.  Neighbouring shards therefore both track every
vehicle in the overlap zone around their seam, from the same boxes; the
:class:`~i24_track.shard_merge.ShardMerger` pairs their tracks there and hands the id over,
so a vehicle crosses a seam with one id.  Each shard's tracker draws ids from its own block
(:meth:`Shard.id_start`), so the shards' ids never collide and the merged ids are shard ids.

Hand-off by overlap, not by a state message: each side's tracker keeps its own state from
the same boxes (nothing to serialize or to lose in flight, a shard restarts cold and picks
the vehicles up from the boxes), and the hand-off is decided where both states exist.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from i24_msgs_py.arrays import RoadwayBoxesArray
from i24_msgs_py.errors import ConfigError

__all__ = ["DEFAULT_OVERLAP_FT", "ID_BLOCK", "Shard", "box_centres", "check_shards",
           "parse_shard", "seams"]

#: ids of shard k are k * ID_BLOCK + 1, + 2, ...: 10^12 tracks per shard before they meet
ID_BLOCK = 10**12
#: each side of a seam tracks this far into its neighbour (ft): far enough that both
#: trackers are past their births at the overlap's far edge where the merger pairs them
#: (within ``MergeConfig.handoff_ft`` of the seam).  On the default scenario, 300 ft let 7
#: of 366 crossings change id (three shards); 800 ft, none the single tracker keeps.
DEFAULT_OVERLAP_FT = 800.0
_DIRECTIONS = {0: "both", 1: "eb", -1: "wb"}
_DIRECTION_OF = {v: k for k, v in _DIRECTIONS.items()}


def box_centres(x: np.ndarray, length: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(N,) ft: the centre along the road of boxes or tracks whose reference point ``x`` is
    the back-bottom-centre (they span ``x .. x + length * direction``)."""
    return np.asarray(x, np.float64) + np.asarray(direction, np.float64) * np.asarray(
        length, np.float64) / 2.0


@dataclass(frozen=True)
class Shard:
    """One tracker's part of the road.

    Attributes:
        name: the shard's name (topics, node names, errors).
        index: its id block (ids ``index * ID_BLOCK + 1 ...``), unique per deployment.
        direction: +1 eastbound only, -1 westbound only, 0 both.
        x_min_ft, x_max_ft: the core range ``[x_min, x_max)`` of centres it publishes (ft,
            +-inf for the ends of the road).
        overlap_ft: how far beyond the core it tracks (ft).
    """

    name: str
    index: int = 0
    direction: int = 0
    x_min_ft: float = -math.inf
    x_max_ft: float = math.inf
    overlap_ft: float = DEFAULT_OVERLAP_FT

    def __post_init__(self) -> None:
        where = f"shard {self.name!r}"
        if self.direction not in _DIRECTIONS:
            raise ConfigError(f"{where}: direction must be +1 (eb), -1 (wb) or 0 (both), "
                              f"got {self.direction!r}")
        if not self.x_min_ft < self.x_max_ft:
            raise ConfigError(f"{where}: x range [{self.x_min_ft}, {self.x_max_ft}) is empty")
        if not (math.isfinite(self.overlap_ft) and self.overlap_ft >= 0):
            raise ConfigError(f"{where}: overlap_ft must be >= 0, got {self.overlap_ft}")
        if not 0 <= self.index < 2**63 // ID_BLOCK:
            raise ConfigError(f"{where}: index {self.index} out of range")

    @property
    def spec(self) -> str:
        """The shard as one text ``NAME:INDEX:DIRECTION:X_MIN:X_MAX:OVERLAP`` (direction
        ``eb``, ``wb`` or ``both``; ft, ``-inf`` / ``inf`` for open ends), e.g.
        ``s1:1:both:2992.5:inf:800``: a node parameter (:func:`parse_shard`)."""
        return (f"{self.name}:{self.index}:{_DIRECTIONS[self.direction]}:{self.x_min_ft:g}:"
                f"{self.x_max_ft:g}:{self.overlap_ft:g}")

    @property
    def id_start(self) -> int:
        """The first id of this shard's tracker."""
        return self.index * ID_BLOCK + 1

    @property
    def tracked_range(self) -> tuple[float, float]:
        """``[x_min - overlap, x_max + overlap)`` ft: the centres of the boxes it tracks."""
        return self.x_min_ft - self.overlap_ft, self.x_max_ft + self.overlap_ft

    def serves(self, direction: np.ndarray) -> np.ndarray:
        """(N,) bool: which directions this shard tracks."""
        direction = np.asarray(direction)
        return np.ones(direction.shape, bool) if self.direction == 0 else (
            direction == self.direction)

    def tracks_boxes(self, boxes: RoadwayBoxesArray) -> np.ndarray:
        """(N,) bool: the boxes this shard's tracker takes (direction, tracked range)."""
        lo, hi = self.tracked_range
        c = box_centres(boxes.x, boxes.length, boxes.direction)
        return self.serves(boxes.direction) & (c >= lo) & (c < hi)

    def owns(self, centre_ft: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """(N,) bool: which tracks, by centre (ft) and direction, this shard publishes."""
        c = np.asarray(centre_ft)
        return self.serves(direction) & (c >= self.x_min_ft) & (c < self.x_max_ft)


def parse_shard(text: str, where: str = "shard") -> Shard:
    """The :class:`Shard` of a :attr:`Shard.spec` text; ``where`` names it in errors."""
    parts = text.split(":")
    if len(parts) != 6:
        raise ConfigError(f"{where}: {text!r} is not NAME:INDEX:DIRECTION:X_MIN:X_MAX:OVERLAP "
                          "(e.g. s1:1:both:2992.5:inf:800)")
    name, index, direction, x_min, x_max, overlap = parts
    if direction not in _DIRECTION_OF:
        raise ConfigError(f"{where}: direction {direction!r} is not eb, wb or both")
    try:
        numbers = [float(v) for v in (x_min, x_max, overlap)]
        number = int(index)
    except ValueError:
        raise ConfigError(f"{where}: {text!r}: index, x range and overlap must be numbers")\
            from None
    return Shard(name, number, _DIRECTION_OF[direction], *numbers)


def _chain(shards: Sequence[Shard], direction: int) -> list[Shard]:
    return sorted((s for s in shards if s.direction in (0, direction)),
                  key=lambda s: s.x_min_ft)


def check_shards(shards: Sequence[Shard]) -> None:
    """Refuse shards that do not tile the road: per direction, core ranges from -inf to
    +inf with no gap and no overlap; names and id blocks unique."""
    if not shards:
        raise ConfigError("no tracker shards")
    for attr in ("name", "index"):
        values = [getattr(s, attr) for s in shards]
        twice = sorted({str(v) for v in values if values.count(v) > 1})
        if twice:
            raise ConfigError(f"tracker shards: {attr} used twice: {', '.join(twice)}")
    for direction in (1, -1):
        chain, label = _chain(shards, direction), _DIRECTIONS[direction]
        if not chain:
            raise ConfigError(f"tracker shards: no shard tracks {label}")
        if chain[0].x_min_ft != -math.inf:
            raise ConfigError(f"tracker shards ({label}): {chain[0].name!r} starts at "
                              f"x = {chain[0].x_min_ft} ft; the first must start at -inf")
        if chain[-1].x_max_ft != math.inf:
            raise ConfigError(f"tracker shards ({label}): {chain[-1].name!r} ends at "
                              f"x = {chain[-1].x_max_ft} ft; the last must end at +inf")
        for a, b in itertools.pairwise(chain):
            if a.x_max_ft != b.x_min_ft:
                kind = "a gap" if a.x_max_ft < b.x_min_ft else "an overlap of core ranges"
                raise ConfigError(f"tracker shards ({label}): {kind} between {a.name!r} "
                                  f"(ends {a.x_max_ft} ft) and {b.name!r} (starts "
                                  f"{b.x_min_ft} ft)")


def seams(shards: Sequence[Shard]) -> list[tuple[int, float]]:
    """The seams, ``(direction, x ft)``, where a track passes from one shard to the next."""
    return [(d, a.x_max_ft) for d in (1, -1)
            for a, _ in itertools.pairwise(_chain(shards, d))]

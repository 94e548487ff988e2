"""ROS-free, validated containers for the per-frame messages (struct of arrays).

Each class mirrors one ``i24_msgs`` message: one numpy array per field, N entries per box or
track.  Construction copies the inputs into read-only arrays of the message's dtype (the
caller's arrays are never changed or aliased) and checks shapes and lengths, raising
:class:`~i24_msgs_py.errors.FieldError` that names the field.

Corner order of a 3D box (the seed's names; b/f = back/front, b/t = bottom/top, l/r = left /
right as seen in the direction of travel), index: name ::

    0 fbr  1 fbl  2 bbr  3 bbl  4 ftr  5 ftl  6 btr  7 btl
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import IntEnum
from typing import Any

import numpy as np

from i24_msgs_py.errors import FieldError

__all__ = [
    "CORNER_NAMES",
    "ColumnSpec",
    "Direction",
    "HomographyRecord",
    "HomographySource",
    "ImageBoxesArray",
    "RoadwayBoxesArray",
    "TrackStatus",
    "TracksArray",
]

CORNER_NAMES: tuple[str, ...] = ("fbr", "fbl", "bbr", "bbl", "ftr", "ftl", "btr", "btl")


class Direction(IntEnum):
    """Travel direction as carried in ``int8[] direction`` arrays."""

    EB = 1
    WB = -1


class HomographySource(IntEnum):
    """Where a homography came from (``Homography.SOURCE_*``)."""

    REFERENCE = 0
    STATIC = 1
    DYNAMIC = 2
    SIFT = 3
    ONLINE = 4


class TrackStatus(IntEnum):
    """Track state (``Tracks.STATUS_*``)."""

    TENTATIVE = 0
    CONFIRMED = 1
    LOST = 2


@dataclass(frozen=True)
class ColumnSpec:
    """One array field of a message: its name, dtype and the trailing shape of one item."""

    name: str
    dtype: np.dtype[Any]
    item_shape: tuple[int, ...] = ()

    @property
    def item_size(self) -> int:
        """Number of scalars per item in the flat message array (16 for corners)."""
        return int(np.prod(self.item_shape, dtype=np.int64)) if self.item_shape else 1


def _column(owner: str, spec: ColumnSpec, value: object, n: int | None) -> np.ndarray:
    """Copy ``value`` into a read-only array of ``spec``; check its shape against ``n`` items."""
    name = f"{owner}.{spec.name}"
    try:
        arr = np.array(value, dtype=spec.dtype, copy=True)
    except (TypeError, ValueError) as exc:
        raise FieldError(name, f"cannot convert to {spec.dtype}: {exc}") from None
    if arr.ndim == 0 or arr.shape[1:] != spec.item_shape:
        if arr.size == 0 and n in (None, 0):
            arr = arr.reshape((0, *spec.item_shape))
        else:
            want = "(N" + "".join(f", {d}" for d in spec.item_shape) + ")"
            raise FieldError(name, f"shape {arr.shape} is not {want}")
    if n is not None and arr.shape[0] != n:
        raise FieldError(name, f"has {arr.shape[0]} entries, expected {n} (one per item)")
    arr.setflags(write=False)
    return arr


class _Columns:
    """Mixin: validates the ``COLUMNS`` of a frozen dataclass on construction."""

    COLUMNS: tuple[ColumnSpec, ...] = ()

    def _validate_columns(self) -> None:
        owner = type(self).__name__.removesuffix("Array")
        n: int | None = None
        for spec in self.COLUMNS:
            arr = _column(owner, spec, getattr(self, spec.name), n)
            n = arr.shape[0]
            object.__setattr__(self, spec.name, arr)

    def __len__(self) -> int:
        return int(getattr(self, self.COLUMNS[0].name).shape[0])

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for f in fields(self):  # type: ignore[arg-type]
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                if a.shape != b.shape or not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    def select(self, mask: np.ndarray) -> Any:
        """A new container with the items where ``mask`` (bool (N,) or index array) holds."""
        kwargs = {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]
        for spec in self.COLUMNS:
            kwargs[spec.name] = kwargs[spec.name][mask]
        return type(self)(**kwargs)

    @classmethod
    def trusted(cls, **values: Any) -> Any:
        """Internal hot paths only (e.g. a tracker's per-step selections): a container
        built WITHOUT validation from every field's value, each column already an array of
        its spec's dtype and item shape, all of one length, and owned by the new container
        (fresh, not held by any caller: it is made read-only here)."""
        obj = object.__new__(cls)
        for f in fields(cls):  # type: ignore[arg-type]
            value = values[f.name]
            if isinstance(value, np.ndarray) and value.flags.writeable:
                value.setflags(write=False)
            object.__setattr__(obj, f.name, value)
        return obj


_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)
_U8, _I8, _U64 = np.dtype(np.uint8), np.dtype(np.int8), np.dtype(np.uint64)
_EMPTY = np.zeros(0)


@dataclass(frozen=True, eq=False)
class ImageBoxesArray(_Columns):
    """3D boxes of one camera frame in pixels.

    Attributes:
        stamp_ns: capture time of the frame, ns since the epoch.
        camera_id: camera name, e.g. ``"P10C01"``.
        corners: (N, 8, 2) float32, corner (x = column, y = row) in px, order ``CORNER_NAMES``.
        classes: (N,) uint8 vehicle class ids (:class:`~i24_msgs_py.classes.VehicleClass`).
        confidences: (N,) float32 detector confidence in [0, 1].
    """

    stamp_ns: int
    camera_id: str
    corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 8, 2)))
    classes: np.ndarray = field(default_factory=lambda: _EMPTY)
    confidences: np.ndarray = field(default_factory=lambda: _EMPTY)

    COLUMNS = (
        ColumnSpec("corners", _F32, (8, 2)),
        ColumnSpec("classes", _U8),
        ColumnSpec("confidences", _F32),
    )

    def __post_init__(self) -> None:
        self._validate_columns()


@dataclass(frozen=True, eq=False)
class RoadwayBoxesArray(_Columns):
    """Boxes in roadway coordinates (ft); reference point is the back-bottom-center.

    Attributes:
        stamp_ns: capture time, ns since the epoch.
        x: (N,) float64 ft along the median spline.
        y: (N,) float32 ft across (EB positive, WB negative).
        length, width, height: (N,) float32 ft.
        direction: (N,) int8, +1 EB, -1 WB (:class:`Direction`).
        classes: (N,) uint8 class ids.  confidences: (N,) float32 in [0, 1].
        camera_ids: (N,) source camera of each box (``""`` if fused).
    """

    stamp_ns: int
    x: np.ndarray = field(default_factory=lambda: _EMPTY)
    y: np.ndarray = field(default_factory=lambda: _EMPTY)
    length: np.ndarray = field(default_factory=lambda: _EMPTY)
    width: np.ndarray = field(default_factory=lambda: _EMPTY)
    height: np.ndarray = field(default_factory=lambda: _EMPTY)
    direction: np.ndarray = field(default_factory=lambda: _EMPTY)
    classes: np.ndarray = field(default_factory=lambda: _EMPTY)
    confidences: np.ndarray = field(default_factory=lambda: _EMPTY)
    camera_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))

    COLUMNS = (
        ColumnSpec("x", _F64),
        ColumnSpec("y", _F32),
        ColumnSpec("length", _F32),
        ColumnSpec("width", _F32),
        ColumnSpec("height", _F32),
        ColumnSpec("direction", _I8),
        ColumnSpec("classes", _U8),
        ColumnSpec("confidences", _F32),
        ColumnSpec("camera_ids", np.dtype(object)),
    )

    def __post_init__(self) -> None:
        self._validate_columns()
        ids = self.camera_ids.tolist()
        if set(map(type, ids)) - {str} and not all(isinstance(c, str) for c in ids):
            raise FieldError("RoadwayBoxes.camera_ids", "entries must be str")


@dataclass(frozen=True, eq=False)
class TracksArray(_Columns):
    """Track states in roadway coordinates (ft) at one time.

    Attributes:
        stamp_ns: time the states refer to, ns since the epoch.
        ids: (N,) uint64 track ids.
        x: (N,) float64 ft (back-bottom-center).  y: (N,) float32 ft.
        length, width, height: (N,) float32 ft.  speed: (N,) float32 ft/s along x (signed).
        direction: (N,) int8.  classes: (N,) uint8.  confidences: (N,) float32.
        status: (N,) uint8 (:class:`TrackStatus`).
    """

    stamp_ns: int
    ids: np.ndarray = field(default_factory=lambda: _EMPTY)
    x: np.ndarray = field(default_factory=lambda: _EMPTY)
    y: np.ndarray = field(default_factory=lambda: _EMPTY)
    length: np.ndarray = field(default_factory=lambda: _EMPTY)
    width: np.ndarray = field(default_factory=lambda: _EMPTY)
    height: np.ndarray = field(default_factory=lambda: _EMPTY)
    speed: np.ndarray = field(default_factory=lambda: _EMPTY)
    direction: np.ndarray = field(default_factory=lambda: _EMPTY)
    classes: np.ndarray = field(default_factory=lambda: _EMPTY)
    confidences: np.ndarray = field(default_factory=lambda: _EMPTY)
    status: np.ndarray = field(default_factory=lambda: _EMPTY)

    COLUMNS = (
        ColumnSpec("ids", _U64),
        ColumnSpec("x", _F64),
        ColumnSpec("y", _F32),
        ColumnSpec("length", _F32),
        ColumnSpec("width", _F32),
        ColumnSpec("height", _F32),
        ColumnSpec("speed", _F32),
        ColumnSpec("direction", _I8),
        ColumnSpec("classes", _U8),
        ColumnSpec("confidences", _F32),
        ColumnSpec("status", _U8),
    )

    def __post_init__(self) -> None:
        self._validate_columns()


@dataclass(frozen=True, eq=False)
class HomographyRecord(_Columns):
    """One camera-side's calibration valid over ``[valid_from_ns, valid_until_ns)``.

    Attributes:
        camera_id: camera name.  direction: :class:`Direction` of the side (EB / WB).
        h: (3, 3) float64, image px -> state plane ft (z = 0).
        p: (3, 4) float64, state plane (x, y, z, 1) ft -> image px (homogeneous).
        valid_from_ns, valid_until_ns: validity interval; ``valid_until_ns = 0`` is open-ended.
        source: :class:`HomographySource`.  valid: False where the homography is undefined.
    """

    camera_id: str
    direction: Direction
    h: np.ndarray
    p: np.ndarray
    valid_from_ns: int = 0
    valid_until_ns: int = 0
    source: HomographySource = HomographySource.REFERENCE
    valid: bool = True

    def __post_init__(self) -> None:
        for name, shape in (("h", (3, 3)), ("p", (3, 4))):
            try:
                arr = np.array(getattr(self, name), dtype=np.float64, copy=True)
                arr = arr.reshape(shape)
            except (TypeError, ValueError):
                raise FieldError(f"Homography.{name}", f"must hold {shape[0] * shape[1]} numbers "
                                 f"({shape[0]}x{shape[1]})") from None
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        try:
            object.__setattr__(self, "direction", Direction(int(self.direction)))
            object.__setattr__(self, "source", HomographySource(int(self.source)))
        except ValueError as exc:
            raise FieldError("Homography", str(exc)) from None
        if self.valid_until_ns and self.valid_until_ns < self.valid_from_ns:
            raise FieldError("Homography.valid_until", "ends before valid_from")

    def __len__(self) -> int:
        return 1

    def covers(self, stamp_ns: int) -> bool:
        """True if ``stamp_ns`` lies in the validity interval."""
        return self.valid_from_ns <= stamp_ns and (
            self.valid_until_ns == 0 or stamp_ns < self.valid_until_ns
        )

"""The vehicle class table of the I-24 MOTION system: the one place class ids are defined.

Indices follow the seed and its fitted Kalman parameters (``kf_params_save4.json``):
0 sedan, 1 midsize, 2 van, 3 pickup, 4 semi, 5 truck (other), 6 motorcycle, 7 trailer.
"""

from __future__ import annotations

from enum import IntEnum

from i24_msgs_py.errors import UnknownNameError

__all__ = ["CLASS_NAMES", "MEAN_SIZE_FT", "NUM_CLASSES", "VehicleClass", "class_from_name"]


class VehicleClass(IntEnum):
    """Vehicle class id as carried in the ``classes`` arrays (uint8)."""

    SEDAN = 0
    MIDSIZE = 1
    VAN = 2
    PICKUP = 3
    SEMI = 4
    TRUCK = 5
    MOTORCYCLE = 6
    TRAILER = 7

    @property
    def label(self) -> str:
        """The seed's name of the class (as in the calibration data files)."""
        return CLASS_NAMES[self]


CLASS_NAMES: dict[VehicleClass, str] = {
    VehicleClass.SEDAN: "sedan",
    VehicleClass.MIDSIZE: "midsize",
    VehicleClass.VAN: "van",
    VehicleClass.PICKUP: "pickup",
    VehicleClass.SEMI: "semi",
    VehicleClass.TRUCK: "truck (other)",
    VehicleClass.MOTORCYCLE: "motorcycle",
    VehicleClass.TRAILER: "trailer",
}
NUM_CLASSES = len(VehicleClass)

#: Mean (length, width, height) ft per class, as fitted by the I-24 authors
#: (``class_size`` of ``kalman_filter_params/kf_params_save4.json``; a test checks the copy).
MEAN_SIZE_FT: dict[VehicleClass, tuple[float, float, float]] = {
    VehicleClass.SEDAN: (14.988182, 5.762736, 5.640231),
    VehicleClass.MIDSIZE: (15.212268, 6.157264, 6.133475),
    VehicleClass.VAN: (18.579582, 7.101073, 6.856659),
    VehicleClass.PICKUP: (20.831322, 6.952858, 6.435376),
    VehicleClass.SEMI: (69.652565, 9.147411, 18.205000),
    VehicleClass.TRUCK: (38.864735, 8.273844, 10.660969),
    VehicleClass.MOTORCYCLE: (7.569653, 3.301581, 1.320440),
    VehicleClass.TRAILER: (25.100164, 7.573835, 7.057938),
}

_ALIASES = {"truck": VehicleClass.TRUCK, "truck (other)": VehicleClass.TRUCK}


def class_from_name(name: str) -> VehicleClass:
    """Map a class name (the seed's, case-insensitive; ``truck`` = ``truck (other)``) to its id.

    Raises:
        UnknownNameError: (a KeyError) naming the unknown class and listing the known ones.
    """
    key = name.strip().lower()
    if key in _ALIASES:
        return _ALIASES[key]
    for cls, label in CLASS_NAMES.items():
        if label == key or cls.name.lower() == key:
            return cls
    known = ", ".join(CLASS_NAMES.values())
    raise UnknownNameError(f"unknown vehicle class {name!r}; known: {known}")

"""The vehicle class table of the I-24 MOTION system: the one place class ids are defined.

Indices follow the seed and its fitted Kalman parameters (``kf_params_save4.json``):
0 sedan, 1 midsize, 2 van, 3 pickup, 4 semi, 5 truck (other), 6 motorcycle, 7 trailer.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["VehicleClass", "CLASS_NAMES", "class_from_name", "NUM_CLASSES"]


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

_ALIASES = {"truck": VehicleClass.TRUCK, "truck (other)": VehicleClass.TRUCK}


def class_from_name(name: str) -> VehicleClass:
    """Map a class name (the seed's, case-insensitive; ``truck`` = ``truck (other)``) to its id.

    Raises:
        KeyError: naming the unknown class and listing the known ones.
    """
    key = name.strip().lower()
    if key in _ALIASES:
        return _ALIASES[key]
    for cls, label in CLASS_NAMES.items():
        if label == key or cls.name.lower() == key:
            return cls
    known = ", ".join(CLASS_NAMES.values())
    raise KeyError(f"unknown vehicle class {name!r}; known: {known}")

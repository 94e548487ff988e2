"""Reading the files of a calibration folder: every failure a :class:`CalibrationError` that
names the file and the key (``calibration.json: sides.P01C01_EB.h: expected 3x3, got 2x3``).

Used by :mod:`i24_calib.calibration`; ROS-free.
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from i24_calib.curve import MedianCurve
from i24_calib.yellow import YellowLineOffsets
from i24_msgs_py.classes import VehicleClass, class_from_name
from i24_msgs_py.errors import CalibrationError, UnknownNameError

__all__ = ["SIDE_NAME", "class_sizes", "entry", "matrix", "nan_list", "number",
           "parse_side_name", "points", "read_extents", "read_json", "read_roadway", "side_name"]

_DIRECTIONS = {"EB": 1, "WB": -1}
#: A camera-side name: camera id ``PxxCxx`` and direction ``EB`` / ``WB``, nothing else.
SIDE_NAME = re.compile(r"^(P\d{2}C\d{2})_(EB|WB)$")
_EXTENT_FIELDS = 4


def side_name(camera_id: str, direction: int) -> str:
    """``P01C01`` and +1 -> ``P01C01_EB``."""
    return f"{camera_id}_{'EB' if direction > 0 else 'WB'}"


def parse_side_name(name: str, where: str) -> tuple[str, int]:
    """``P01C01_EB`` -> (``P01C01``, +1); anything else (``P08C01_eb``, ``P08C01``) is a
    :class:`CalibrationError` naming ``where`` (the file, line or option it came from)."""
    match = SIDE_NAME.match(name) if isinstance(name, str) else None
    if match is None:
        raise CalibrationError(f"camera-side {name!r} is not of the form PxxCxx_EB or "
                               "PxxCxx_WB", path=where)
    return match.group(1), _DIRECTIONS[match.group(2)]


def read_json(path: Path, mapping: bool = True) -> Any:
    """The JSON document in ``path`` (a mapping unless ``mapping`` is False)."""
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise CalibrationError("no such file", path=path) from None
    except UnicodeDecodeError:
        raise CalibrationError("not a text (UTF-8) file", path=path) from None
    except OSError as exc:
        raise CalibrationError(f"cannot read ({exc.strerror or exc})", path=path) from None
    except json.JSONDecodeError as exc:
        raise CalibrationError(f"not valid JSON ({exc})", path=path) from None
    if mapping and not isinstance(doc, dict):
        raise CalibrationError(f"must be a JSON object, got {type(doc).__name__}", path=path)
    return doc


def entry(doc: Any, name: str, path: Path, where: str = "") -> Any:
    """``doc[name]``; a missing key (or ``doc`` not a mapping) names ``where.name``."""
    key = f"{where}.{name}" if where else name
    if not isinstance(doc, dict):
        raise CalibrationError(f"expected an object, got {type(doc).__name__}", path=path,
                               key=where or "(top level)")
    if name not in doc:
        raise CalibrationError("missing", path=path, key=key)
    return doc[name]


def _shape(value: Any) -> str:
    try:
        return "x".join(str(n) for n in np.shape(value)) or "a scalar"
    except ValueError:  # ragged rows
        return "ragged rows"


def matrix(value: Any, rows: int, cols: int, path: Path, key: str) -> np.ndarray:
    """A ``rows`` x ``cols`` float array from nested lists (``None`` = NaN)."""
    try:
        out = np.array([[np.nan if v is None else v for v in row] for row in value],
                       dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationError(f"expected {rows}x{cols} numbers, got {_shape(value)}",
                               path=path, key=key) from None
    if out.shape != (rows, cols):
        raise CalibrationError(f"expected {rows}x{cols}, got {_shape(out)}", path=path,
                               key=key)
    return out


def points(value: Any, path: Path, key: str, flat: bool = False) -> np.ndarray:
    """(N, 2) float points from ``[[x, y], ...]`` (or ``[x, y, x, y, ...]`` if ``flat``)."""
    try:
        out = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationError(f"expected Nx2 numbers, got {_shape(value)}", path=path,
                               key=key) from None
    if flat and out.ndim == 1 and len(out) % 2 == 0:
        out = out.reshape(-1, 2)
    if out.size == 0:
        return out.reshape(0, 2)
    if out.ndim != 2 or out.shape[1] != 2:
        raise CalibrationError(f"expected Nx2, got {_shape(out)}", path=path, key=key)
    return out


def nan_list(a: np.ndarray) -> list[Any]:
    """Rows of ``a`` as lists with NaN as ``None`` (JSON has no NaN)."""
    return [[None if not math.isfinite(v) else float(v) for v in row] for row in a.tolist()]


def read_extents(path: Path) -> dict[str, tuple[float, float, float, float]]:
    """``NAME=xmin,xmax,ymin,ymax`` lines, ``#`` comments and blank lines skipped (missing
    file: no extents); any other line is an error naming the file and line."""
    if not path.is_file():
        return {}
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"cannot read ({exc})", path=path) from None
    out = {}
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        where = f"{path} line {number}"
        name, eq, values = stripped.partition("=")
        fields_ = values.split(",")
        if not eq or len(fields_) != _EXTENT_FIELDS:
            raise CalibrationError(f"expected NAME=xmin,xmax,ymin,ymax, got {stripped!r}",
                                   path=where)
        parse_side_name(name.strip(), where)
        try:
            nums = [float(v) for v in fields_]
        except ValueError:
            raise CalibrationError(f"not a number in {values!r}", path=where) from None
        out[name.strip()] = (nums[0], nums[1], nums[2], nums[3])
    return out


def class_sizes(sizes: Any, path: Path, key: str
                 ) -> dict[VehicleClass, tuple[float, float, float]]:
    """``{name: [l, w, h]}`` -> ``{VehicleClass: (l, w, h)}``; errors name ``key.name``."""
    if not isinstance(sizes, dict):
        raise CalibrationError(f"expected an object, got {type(sizes).__name__}", path=path,
                               key=key)
    out = {}
    for name, v in sizes.items():
        try:
            cls = class_from_name(name)
        except UnknownNameError as exc:
            raise CalibrationError(str(exc), path=path, key=f"{key}.{name}") from None
        try:
            lwh = [float(x) for x in v]
        except (TypeError, ValueError):
            lwh = []
        if len(lwh) != 3:
            raise CalibrationError(f"expected [length, width, height] ft, got {v!r}",
                                   path=path, key=f"{key}.{name}")
        out[cls] = (lwh[0], lwh[1], lwh[2])
    return out


def number(value: Any, path: Path, key: str) -> float:
    """``value`` as a float; anything but a JSON number names ``key``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CalibrationError(f"expected a number, got {value!r}", path=path, key=key)
    return float(value)


def read_roadway(path: Path) -> tuple[MedianCurve, YellowLineOffsets | None]:
    """The median curve and yellow-line offsets of ``roadway.npz``; errors name the array."""
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("points", "tangents", "ds", "u0") if k not in z]
            if missing:
                raise CalibrationError("missing", path=path, key=", ".join(missing))
            curve = MedianCurve(z["points"], z["tangents"], ds=float(z["ds"]),
                                u0=float(z["u0"]))
            yellow = (YellowLineOffsets(float(z["gamma_x0"]), float(z["gamma_step"]),
                                        z["gamma_eb"], z["gamma_wb"])
                      if "gamma_eb" in z else None)
    except FileNotFoundError:
        raise CalibrationError("no such file", path=path) from None
    except CalibrationError as exc:
        raise exc if exc.path else CalibrationError(str(exc), path=path) from None
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise CalibrationError(f"not a valid roadway file ({exc})", path=path) from None
    return curve, yellow

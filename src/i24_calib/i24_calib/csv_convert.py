"""``i24-calib convert``: CSVs of points or boxes from one coordinate system to another.

Systems: ``image`` (px; needs a camera-side), ``state`` (EPSG:2274 ft), ``roadway`` (ft),
``lonlat`` (WGS84 degrees).  Point CSVs have columns ``x,y`` (``z`` too for state -> image);
box CSVs (image <-> roadway only) have 16 corner columns ``fbr_x,fbr_y,...,btl_y`` (and
optionally ``class``) or ``x,y,length,width,height,direction``.  Every output row carries a
``reason`` column (0 = converted; see :class:`i24_calib.validity.Invalid`).  ROS-free.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration, parse_side_name
from i24_calib.geodesy import lonlat_to_state, state_to_lonlat
from i24_calib.homography import apply_homography, in_front, project_to_image
from i24_calib.validity import Invalid, describe
from i24_msgs_py.arrays import CORNER_NAMES
from i24_msgs_py.classes import NUM_CLASSES
from i24_msgs_py.errors import ConfigError, FieldError

__all__ = ["CORNER_COLUMNS", "ROADWAY_COLUMNS", "SYSTEMS", "convert_boxes", "convert_points",
           "read_columns", "side_of"]

SYSTEMS = ("image", "state", "roadway", "lonlat")
CORNER_COLUMNS = [f"{c}_{a}" for c in CORNER_NAMES for a in ("x", "y")]
ROADWAY_COLUMNS = ["x", "y", "length", "width", "height", "direction"]


def _number(text: str, path: Path, line: int, column: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise FieldError(f"{path} line {line}: column {column}",
                         f"not a number ({text!r})") from None


def _read_csv(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and (line number, fields) rows; blank lines skipped, a row with more or fewer
    fields than the header is an error naming the file and line."""
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = [h.strip() for h in next(reader, [])]
            rows = []
            for row in reader:
                if not any(v.strip() for v in row):
                    continue
                if len(row) != len(header):
                    raise FieldError(f"{path} line {reader.line_num}",
                                     f"{len(row)} field(s), the header has {len(header)}")
                rows.append((reader.line_num, row))
    except FileNotFoundError:
        raise FieldError(str(path), "no such file") from None
    except UnicodeDecodeError:
        raise FieldError(str(path), "not a text (UTF-8) CSV file") from None
    return header, rows


def read_columns(path: Path, columns: Sequence[str], optional: Sequence[str] = ()
                 ) -> np.ndarray:
    """(N, len(columns) + len(optional)) floats of a CSV with a header (a missing optional
    column is NaN); a missing column, bad row or non-number names the file and line."""
    header, rows = _read_csv(path)
    missing = [c for c in columns if c not in header]
    if missing:
        raise FieldError(str(path), f"missing column(s) {', '.join(missing)}")
    out = np.full((len(rows), len(columns) + len(optional)), np.nan)
    for j, name in enumerate([*columns, *optional]):
        if name in header:
            k = header.index(name)
            out[:, j] = [_number(row[k], path, line, name) for line, row in rows]
    return out


def _write_rows(path: Path, columns: Sequence[str], values: np.ndarray,
                reason: np.ndarray) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*columns, "reason"])
        for row, r in zip(values.tolist(), reason.tolist(), strict=True):
            writer.writerow([*row, r])


def side_of(name: str | None) -> tuple[str, int]:
    """The camera-side of ``--side`` (needed for image coordinates)."""
    if not name:
        raise ConfigError("--side NAME (e.g. P10C01_EB) is needed for image coordinates")
    return parse_side_name(name, "--side")


def _points_to_state(cal: Calibration, src: str, pts: np.ndarray,
                     side: str | None) -> tuple[np.ndarray, np.ndarray]:
    if src == "state":
        return pts[:, :2], np.zeros(len(pts), np.uint8)
    if src == "lonlat":
        return lonlat_to_state(pts[:, :2]), np.zeros(len(pts), np.uint8)
    if src == "roadway":
        return cal.roadway.roadway_to_state(pts[:, 0], pts[:, 1])
    s = cal.side(*side_of(side))
    if not s.valid:
        return np.full((len(pts), 2), np.nan), np.full(len(pts), Invalid.NO_HOMOGRAPHY, np.uint8)
    out, _ = apply_homography(s.h, pts[:, :2])
    front = in_front(s.p, np.column_stack([out, np.zeros(len(out))]))
    return out, np.where(front, 0, Invalid.ABOVE_HORIZON).astype(np.uint8)


def _state_to_points(cal: Calibration, dst: str, xy: np.ndarray, z: np.ndarray,
                     side: str | None) -> tuple[np.ndarray, np.ndarray]:
    zeros = np.zeros(len(xy), np.uint8)
    if dst == "state":
        return xy, zeros
    if dst == "lonlat":
        return state_to_lonlat(xy), zeros
    if dst == "roadway":
        rp = cal.roadway.state_to_roadway(xy)
        return np.column_stack([rp.x, rp.y]), rp.reason
    s = cal.side(*side_of(side))
    return project_to_image(s.p, np.column_stack([xy, z])), zeros


def convert_points(cal: Calibration, src: str, dst: str, input_csv: Path, output_csv: Path,
                   side: str | None = None) -> list[str]:
    """Convert a point CSV (through the state plane); the summary lines."""
    if "image" in (src, dst):
        side_of(side)
    has_z = src == "state" and dst == "image"
    pts = read_columns(input_csv, ["x", "y", "z"] if has_z else ["x", "y"])
    xy, r1 = _points_to_state(cal, src, pts, side)
    z = pts[:, 2] if has_z else np.zeros(len(pts))
    out, r2 = _state_to_points(cal, dst, xy, z, side)
    reason = np.where(r1 != 0, r1, r2)
    _write_rows(output_csv, ["x", "y"], out, reason)
    return [f"converted {len(pts)} points {src} -> {dst}: {describe(reason)}"]


def convert_boxes(cal: Calibration, src: str, dst: str, input_csv: Path, output_csv: Path,
                  side: str | None = None) -> list[str]:
    """Convert a box CSV between ``image`` and ``roadway`` in one camera-side; the summary
    lines."""
    camera, direction = side_of(side)
    lines = []
    if (src, dst) == ("image", "roadway"):
        table = read_columns(input_csv, CORNER_COLUMNS, optional=["class"])
        corners = table[:, :16].reshape(-1, 8, 2)
        classes = None if np.isnan(table[:, 16]).all() else _class_ids(table[:, 16], input_csv)
        rb = cal.image_to_roadway(camera, direction, corners, classes)
        values = np.column_stack([rb.x, rb.y, rb.length, rb.width, rb.height, rb.direction])
        _write_rows(output_csv, ROADWAY_COLUMNS, values, rb.reason)
        reason = rb.reason
        lines.append(f"height from the class (fitted height <= 0): "
                     f"{int(rb.height_from_class.sum())}")
    elif (src, dst) == ("roadway", "image"):
        b = read_columns(input_csv, ROADWAY_COLUMNS)
        corners, reason = cal.roadway_to_image(camera, direction, *b.T)
        _write_rows(output_csv, CORNER_COLUMNS, corners.reshape(-1, 16), reason)
    else:
        raise ConfigError("--boxes converts image <-> roadway only")
    lines.append(f"converted {len(reason)} boxes {src} -> {dst}: {describe(reason)}")
    return lines


def _class_ids(values: np.ndarray, path: Path) -> np.ndarray:
    """The ``class`` column as vehicle class ids (every row needs one, 0..7)."""
    ok = np.isfinite(values) & (values == np.round(values)) & (values >= 0)
    ok &= values < NUM_CLASSES
    if not ok.all():
        raise FieldError(f"{path}: column class", f"data row {int(np.argmin(ok)) + 1} has "
                         f"{values[np.argmin(ok)]!r}, not a class id 0..{NUM_CLASSES - 1}")
    return values.astype(np.int64)

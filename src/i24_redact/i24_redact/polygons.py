"""The redaction polygons file: permanent virtual masks and time-ranged polygons per camera.

The seed (App. 7) blurs the regions with people, private property and stopped police
vehicles, and releases those polygons with their start and end times; one private residence
is masked in every camera at recording time, so no pixel of it is stored (App. 8).  One JSON
file holds both (``i24-i24v import`` writes it from the release's ``final_redactions.cpkl``)::

    {"format": "i24-redactions", "version": 1,
     "image_size": [1920, 1080],          # the pixels the points are in (or "pixels": "1080p")
     "time_origin_ns": 0,                 # start_s / end_s are seconds after this stamp
     "masks": {"P03C01": [[[x, y], ...], ...]},           # virtual masks: always filled black
     "cameras": {"P09C04": [{"points": [[x, y], ...], "start_s": 12.0, "end_s": 40.5,
                             "mode": "blur"}]}}           # "blur" (the seed's) or "fill"

A polygon applies to the frames stamped within ``[start_s, end_s]``, both ends included.
Every problem names the file and the entry (``masks.P03C01[0]``, ``cameras.P09C04[2].end_s``).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from i24_msgs_py.errors import ConfigError

__all__ = ["CAMERA_NAME", "FORMAT", "MODES", "CameraRedactions", "RedactionPlan", "TimedPolygon",
           "read_redactions", "write_redactions"]

FORMAT = "i24-redactions"
#: the instrument's camera names: pole and camera number
CAMERA_NAME = re.compile(r"^P\d{2}C\d{2}$")
MODES = ("blur", "fill")
_PIXELS = {"1080p": (1920, 1080), "4k": (3840, 2160), "540p": (960, 540)}


def _points(value: Any, where: str = "points", path: object = None) -> np.ndarray:
    """(N >= 3, 2) float64 read-only, or a ConfigError naming ``path`` and ``where``."""
    try:
        pts = np.array(value, np.float64)
    except (TypeError, ValueError):
        pts = np.zeros((0, 0))
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ConfigError(f"expected a list of [x, y] points, got {str(value)[:40]}",
                          path=path, key=where)
    if len(pts) < 3:
        raise ConfigError(f"a polygon needs >= 3 points, got {len(pts)}", path=path,
                          key=where)
    if not np.isfinite(pts).all():
        raise ConfigError("points must be finite numbers", path=path, key=where)
    pts.flags.writeable = False
    return pts


@dataclass(frozen=True, eq=False)
class TimedPolygon:
    """One redacted region of a camera for a span of time.

    Attributes:
        points: (N >= 3, 2) image px (x right, y down) of the file's ``image_size``.
        start_s, end_s: seconds after the plan's ``time_origin_ns``, start <= end.
        mode: ``"blur"`` or ``"fill"`` (black).
    """

    points: np.ndarray
    start_s: float
    end_s: float
    mode: str = "blur"

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", _points(self.points))
        if not (math.isfinite(self.start_s) and math.isfinite(self.end_s)):
            raise ConfigError(f"start_s / end_s must be finite, got {self.start_s}, "
                              f"{self.end_s}")
        if self.end_s < self.start_s:
            raise ConfigError(f"end_s ({self.end_s} s) is before start_s ({self.start_s} s)")
        if self.mode not in MODES:
            raise ConfigError(f"mode {self.mode!r} is not one of {', '.join(MODES)}")

    def to_json(self) -> dict[str, Any]:
        return {"points": self.points.tolist(), "start_s": self.start_s,
                "end_s": self.end_s, "mode": self.mode}


@dataclass(frozen=True, eq=False)
class CameraRedactions:
    """What one camera's frames get: ``masks`` always, ``polygons`` within their spans.

    Attributes:
        masks: virtual masks, each (N, 2) px.  polygons: the time-ranged ones.
        image_size: (width, height) px the points are in (None: the frame's own pixels).
        time_origin_ns: the stamp that ``start_s`` / ``end_s`` count from.
    """

    masks: tuple[np.ndarray, ...] = ()
    polygons: tuple[TimedPolygon, ...] = ()
    image_size: tuple[int, int] | None = None
    time_origin_ns: int = 0

    def active(self, stamp_ns: int) -> tuple[TimedPolygon, ...]:
        """The polygons whose ``[start_s, end_s]`` holds the frame's stamp (ns)."""
        t = (int(stamp_ns) - self.time_origin_ns) / 1e9
        return tuple(p for p in self.polygons if p.start_s <= t <= p.end_s)

    def scale_to(self, width: int, height: int) -> np.ndarray:
        """(2,) factors from the file's pixels to a ``width`` x ``height`` frame's."""
        if self.image_size is None:
            return np.ones(2)
        return np.array([width / self.image_size[0], height / self.image_size[1]])


@dataclass(frozen=True)
class RedactionPlan:
    """Every camera's redactions (``cameras()``: those with any)."""

    by_camera: Mapping[str, CameraRedactions] = field(default_factory=dict)

    def for_camera(self, camera_id: str) -> CameraRedactions:
        """The camera's redactions (none for a camera the plan does not name)."""
        return self.by_camera.get(camera_id, CameraRedactions())

    def cameras(self) -> list[str]:
        return sorted(self.by_camera)

    def check_cameras(self, known: Iterable[str], path: object = None) -> None:
        """Refuse a plan that names a camera outside ``known`` (e.g. a calibration's)."""
        known = set(known)
        unknown = sorted(set(self.by_camera) - known)
        if unknown:
            raise ConfigError(f"unknown camera {unknown[0]!r} (not among the {len(known)} "
                              "cameras known)", path=path, key=f"cameras.{unknown[0]}")


def _image_size(doc: dict[str, Any], path: Path) -> tuple[int, int] | None:
    if "image_size" in doc:
        size = doc["image_size"]
        if not (isinstance(size, list) and len(size) == 2
                and all(isinstance(v, int) and v > 0 for v in size)):
            raise ConfigError(f"expected [width, height] px, got {size!r}", path=path,
                              key="image_size")
        return int(size[0]), int(size[1])
    pixels = doc.get("pixels")
    if pixels is None:
        return None
    if str(pixels).lower() not in _PIXELS:
        raise ConfigError(f"unknown {pixels!r}; known: {', '.join(_PIXELS)}", path=path,
                          key="pixels")
    return _PIXELS[str(pixels).lower()]


def _timed(item: Any, path: Path, where: str) -> TimedPolygon:
    if not isinstance(item, dict):
        raise ConfigError("expected {points, start_s, end_s, mode}", path=path, key=where)
    for key in ("points", "start_s", "end_s"):
        if key not in item:
            raise ConfigError(f"missing {key!r}", path=path, key=where)
    try:
        start, end = float(item["start_s"]), float(item["end_s"])
    except (TypeError, ValueError):
        raise ConfigError("start_s / end_s must be numbers", path=path, key=where) from None
    points = _points(item["points"], f"{where}.points", path)
    try:
        return TimedPolygon(points, start, end, item.get("mode", "blur"))
    except ConfigError as exc:   # the polygon's own checks: times and mode
        raise ConfigError(str(exc), path=path, key=where) from None


def _per_camera(doc: dict[str, Any], name: str, path: Path) -> dict[str, list[Any]]:
    section = doc.get(name, {})
    if not isinstance(section, dict):
        raise ConfigError("expected {camera: [...]}", path=path, key=name)
    for cam, items in section.items():
        if not CAMERA_NAME.match(cam):
            raise ConfigError(f"{cam!r} is not a camera name (PXXCXX)", path=path,
                              key=f"{name}.{cam}")
        if not isinstance(items, list):
            raise ConfigError("expected a list", path=path, key=f"{name}.{cam}")
    return section


def read_redactions(path: str | Path, cameras: Iterable[str] | None = None) -> RedactionPlan:
    """Read and validate a redactions file; ``cameras``: refuse any camera not among them."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror}", path=path) from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"not JSON ({exc.msg} at line {exc.lineno})", path=path) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ConfigError(f"not a redactions file (expected \"format\": \"{FORMAT}\")",
                          path=path)
    size = _image_size(doc, path)
    origin = doc.get("time_origin_ns", 0)
    if not isinstance(origin, int) or origin < 0:
        raise ConfigError(f"expected integer ns >= 0, got {origin!r}", path=path,
                          key="time_origin_ns")
    masks, timed = _per_camera(doc, "masks", path), _per_camera(doc, "cameras", path)
    plan = RedactionPlan({cam: CameraRedactions(
        tuple(_points(m, f"masks.{cam}[{k}]", path) for k, m in enumerate(masks.get(cam, []))),
        tuple(_timed(item, path, f"cameras.{cam}[{k}]")
              for k, item in enumerate(timed.get(cam, []))), size, origin)
        for cam in sorted(set(masks) | set(timed))})
    if cameras is not None:
        plan.check_cameras(cameras, path)
    return plan


def write_redactions(plan: RedactionPlan, path: str | Path) -> None:
    """Write ``plan`` as a redactions file (cameras share one image size and time origin)."""
    sizes = {r.image_size for r in plan.by_camera.values()}
    origins = {r.time_origin_ns for r in plan.by_camera.values()}
    if len(sizes) > 1 or len(origins) > 1:
        raise ConfigError("the cameras' image sizes or time origins differ; one file holds "
                          "one of each", path=path)
    doc: dict[str, Any] = {"format": FORMAT, "version": 1,
                           "time_origin_ns": next(iter(origins), 0)}
    size = next(iter(sizes), None)
    if size is not None:
        doc["image_size"] = list(size)
    doc["masks"] = {c: [m.tolist() for m in r.masks] for c, r in plan.by_camera.items()
                    if r.masks}
    doc["cameras"] = {c: [p.to_json() for p in r.polygons] for c, r in plan.by_camera.items()
                      if r.polygons}
    Path(path).write_text(json.dumps(doc, indent=1))

"""``final_redactions.cpkl`` -> an i24_redact redactions file (JSON): per camera, the
redacted image polygons (1080p px) and the time span (s) each applies to.

The pickle maps a camera name (``"P09C04"``) to a list of polygons with a start and an end
time.  Entries are read as dicts (``points``/``polygon``, ``start``/``start_time``,
``end``/``end_time``) or as ``(polygon, start, end)`` sequences; the polygon itself is
checked by :class:`i24_redact.polygons.TimedPolygon`.  Anything else is an error naming the
camera and the entry.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from i24_i24v.unpickle import load_pickle
from i24_msgs_py.errors import ConfigError, I24Error
from i24_redact.polygons import (
    CAMERA_NAME,
    CameraRedactions,
    RedactionPlan,
    TimedPolygon,
    write_redactions,
)

__all__ = ["import_redactions", "read_redactions"]

_RELEASE_PIXELS = (1920, 1080)


def _entry(item: Any, where: str) -> TimedPolygon:
    poly: Any
    start: Any
    end: Any
    if isinstance(item, dict):
        poly = item.get("points", item.get("polygon"))
        start, end = item.get("start", item.get("start_time")), item.get("end",
                                                                       item.get("end_time"))
    elif isinstance(item, tuple | list) and len(item) == 3:
        poly, start, end = item
    else:
        raise I24Error(f"{where}: not a polygon with a start and an end time")
    try:
        t0, t1 = float(start), float(end)
    except (TypeError, ValueError):
        raise I24Error(f"{where}: start / end time missing or not numbers") from None
    try:
        return TimedPolygon(poly, t0, t1, "blur")    # the release blurs them
    except ConfigError as exc:
        raise I24Error(f"{where}: {exc}") from None


def read_redactions(path: Path, time_origin_ns: int = 0) -> RedactionPlan:
    """The release's redactions as a plan (times count from ``time_origin_ns``), validated."""
    data = load_pickle(path)
    if not isinstance(data, dict):
        raise I24Error(f"{path}: expected a dict camera -> polygons")
    out = {}
    for cam, items in data.items():
        if not isinstance(cam, str) or not CAMERA_NAME.match(cam):
            raise I24Error(f"{path}: {cam!r} is not a camera name (PXXCXX)")
        if not isinstance(items, list | tuple):
            raise I24Error(f"{path}: {cam}: expected a list of polygons")
        out[cam] = CameraRedactions(
            polygons=tuple(_entry(item, f"{path}: {cam} entry {k}")
                           for k, item in enumerate(items)),
            image_size=_RELEASE_PIXELS, time_origin_ns=int(time_origin_ns))
    return RedactionPlan(out)


def import_redactions(path: Path, out: Path, time_origin_ns: int = 0) -> int:
    """Write ``out``, an i24_redact redactions file; returns the number of polygons."""
    plan = read_redactions(path, time_origin_ns)
    write_redactions(plan, out)
    return sum(len(c.polygons) for c in plan.by_camera.values())

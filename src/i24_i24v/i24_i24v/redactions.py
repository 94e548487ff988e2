"""``final_redactions.cpkl`` -> an i24_redact redactions file (JSON): per camera, the
redacted image polygons (1080p px) and the time span (s) each applies to.

The pickle maps a camera name (``"P09C04"``) to a list of polygons with a start and an end
time.  Entries are read as dicts (``points``/``polygon``, ``start``/``start_time``,
``end``/``end_time``) or as ``(polygon, start, end)`` sequences; anything else is an error
naming the camera and the entry.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from i24_i24v.unpickle import load_pickle
from i24_msgs_py.errors import I24Error

__all__ = ["import_redactions", "read_redactions"]

_CAMERA = re.compile(r"^P\d{2}C\d{2}$")


def _entry(item: Any, where: str) -> dict[str, Any]:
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
    pts = np.asarray(poly, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 or not np.isfinite(pts).all():
        raise I24Error(f"{where}: the polygon is not >= 3 finite (x, y) points")
    try:
        t0, t1 = float(start), float(end)
    except (TypeError, ValueError):
        raise I24Error(f"{where}: start / end time missing or not numbers") from None
    if t1 < t0:
        raise I24Error(f"{where}: ends ({t1} s) before it starts ({t0} s)")
    return {"points": pts.tolist(), "start_s": t0, "end_s": t1}


def read_redactions(path: Path) -> dict[str, list[dict[str, Any]]]:
    """The redactions by camera, validated."""
    data = load_pickle(path)
    if not isinstance(data, dict):
        raise I24Error(f"{path}: expected a dict camera -> polygons")
    out = {}
    for cam, items in data.items():
        if not isinstance(cam, str) or not _CAMERA.match(cam):
            raise I24Error(f"{path}: {cam!r} is not a camera name (PXXCXX)")
        if not isinstance(items, list | tuple):
            raise I24Error(f"{path}: {cam}: expected a list of polygons")
        out[cam] = [_entry(item, f"{path}: {cam} entry {k}") for k, item in enumerate(items)]
    return out


def import_redactions(path: Path, out: Path, time_origin_ns: int = 0) -> int:
    """Write ``out``, an i24_redact redactions file (JSON: the polygons blurred, as in the
    release; their times count from ``time_origin_ns``); returns the number of polygons."""
    doc = read_redactions(path)
    cameras = {cam: [{**p, "mode": "blur"} for p in polys] for cam, polys in doc.items()}
    out.write_text(json.dumps({"format": "i24-redactions", "version": 1, "pixels": "1080p",
                               "time_origin_ns": int(time_origin_ns), "cameras": cameras},
                              indent=1))
    return sum(len(v) for v in doc.values())

"""Tracks -> the formats people compare with (``i24-i24v export``).

* ``.npy``: the array format of the authors' later work, one row per state,
  ``[time s, x ft, y ft, length, width, height, class, id]``, sorted by id then time
  (roadway coordinates of this project: x along the median spline, y EB positive).
* ``.json``: I-24 MOTION trajectory documents, one per trajectory, as a JSON array (a
  ``.jsonl`` file: one document per line).  The fields and why:

  ``_id`` (str, the track id), ``local_fragment_id`` (int id), ``direction`` (+1 EB, -1 WB,
  I-24 MOTION's convention), ``coarse_vehicle_class`` (the most frequent class id of the
  project's table, the seed's ids), ``first_timestamp`` / ``last_timestamp`` (s),
  ``starting_x`` / ``ending_x`` (ft), ``timestamp`` (s), ``x_position`` and
  ``y_position`` (ft) per state, ``length`` / ``width`` / ``height`` (ft, the median over
  the track, the benchmark's one size per tracklet) and ``flags`` (empty).  As in the
  I-24 MOTION trajectory releases, x is shifted by the mile-marker offset (x + 309,816.5 ft,
  so mile marker 60 = 316,800 ft) and y is sign-flipped (WB positive).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_msgs_py.errors import I24Error
from i24_track.state_table import states_by_track

__all__ = ["ARRAY_COLUMNS", "MM_OFFSET_FT", "export_tracks", "track_documents", "tracks_array"]

ARRAY_COLUMNS = ("time", "x", "y", "length", "width", "height", "class", "id")
#: roadway x + this = feet from mile 0 (mile marker 60 at roadway x = 6,983.5 ft)
MM_OFFSET_FT = 309_816.5
_NS = 1_000_000_000


def tracks_array(frames: list[TracksArray], origin_ns: int = 0) -> np.ndarray:
    """(n, 8) float64 rows ``ARRAY_COLUMNS``, times in s from ``origin_ns``."""
    c = states_by_track(frames)
    return np.column_stack([(c["stamp_ns"] - origin_ns) / _NS, c["x"], c["y"], c["length"],
                            c["width"], c["height"], c["classes"],
                            c["ids"]]).astype(np.float64)


def track_documents(frames: list[TracksArray], origin_ns: int = 0) -> list[dict[str, Any]]:
    """One I-24 MOTION trajectory document per track id (see the module docstring)."""
    c = states_by_track(frames)
    ids = c["ids"]
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]]) if len(ids) else np.zeros(0, int)
    ends = np.r_[starts[1:], len(ids)].astype(int)
    docs = []
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):   # per track
        t = (c["stamp_ns"][a:b] - origin_ns) / _NS
        x = c["x"][a:b] + MM_OFFSET_FT
        cls = np.bincount(c["classes"][a:b].astype(np.int64)).argmax()
        docs.append({
            "_id": str(int(ids[a])), "local_fragment_id": int(ids[a]),
            "direction": int(np.sign(np.median(c["direction"][a:b])) or 1),
            "coarse_vehicle_class": int(cls),
            "first_timestamp": float(t[0]), "last_timestamp": float(t[-1]),
            "starting_x": float(x[0]), "ending_x": float(x[-1]),
            "timestamp": t.tolist(), "x_position": x.tolist(),
            "y_position": (-c["y"][a:b].astype(np.float64)).tolist(),
            "length": float(np.median(c["length"][a:b])),
            "width": float(np.median(c["width"][a:b])),
            "height": float(np.median(c["height"][a:b])), "flags": []})
    return docs


def export_tracks(frames: list[TracksArray], out: Path, origin_ns: int = 0) -> int:
    """Write ``out`` by its suffix (``.npy``, ``.json``, ``.jsonl``); returns rows or
    documents written."""
    if out.suffix == ".npy":
        arr = tracks_array(frames, origin_ns)
        np.save(out, arr)
        return len(arr)
    if out.suffix in (".json", ".jsonl"):
        docs = track_documents(frames, origin_ns)
        text = ("\n".join(json.dumps(d, allow_nan=False) for d in docs) + "\n"
                if out.suffix == ".jsonl" else json.dumps(docs, allow_nan=False))
        out.write_text(text)
        return len(docs)
    raise I24Error(f"{out}: unknown export format {out.suffix!r} (.npy: state rows, .json / "
                   ".jsonl: I-24 MOTION trajectory documents)")

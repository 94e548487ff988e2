"""What the live page shows, gathered from the graph's topics (ROS-free).

:class:`LiveState` keeps the newest tracks, a bounded time-space history (each track's x
every ``history_every_s`` for the last ``history_s``), the last ``/diagnostics`` values of
every node and the homography source of every camera-side.  :meth:`LiveState.frame` is one
update for the page (JSON-ready: the tracks as columns rounded to 0.1 ft, the time-space
points added since the previous frame, the health tables, and with every
``camera_every``-th frame the camera view's newest frame, :class:`~i24_web.camera_view.
CameraView`); :meth:`LiveState.history` is the
whole time-space history, sent to a page when it connects.  Thread-safe: the node's
callbacks write while the server's loop reads.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from i24_msgs_py.arrays import HomographySource, TracksArray
from i24_web.camera_view import CameraView

__all__ = ["LiveState", "TimeSpacePoints"]


@dataclass(frozen=True)
class TimeSpacePoints:
    """Time-space points of one stamp: every track's x (ft) and direction."""

    stamp_ns: int
    ids: np.ndarray        # (N,) int
    x: np.ndarray          # (N,) ft, the track's centre along the road
    direction: np.ndarray  # (N,) +1 / -1

    def as_json(self) -> dict[str, Any]:
        return {"t": self.stamp_ns / 1e9, "id": self.ids.tolist(),
                "x": np.round(self.x, 1).tolist(), "d": self.direction.tolist()}


def _tracks_json(t: TracksArray) -> dict[str, Any]:
    return {"stamp": t.stamp_ns / 1e9, "n": len(t), "id": t.ids.astype(np.int64).tolist(),
            "x": np.round(t.x, 1).tolist(), "y": np.round(t.y.astype(float), 1).tolist(),
            "l": np.round(t.length.astype(float), 1).tolist(),
            "w": np.round(t.width.astype(float), 1).tolist(),
            "v": np.round(t.speed.astype(float), 1).tolist(),
            "d": t.direction.astype(int).tolist(), "s": t.status.astype(int).tolist()}


@dataclass
class LiveState:
    """The page's data (see the module's docstring)."""

    history_s: float = 120.0
    history_every_s: float = 0.5
    tracks: TracksArray | None = None
    tracks_in: int = 0
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)
    homography_sources: dict[str, str] = field(default_factory=dict)
    #: view (c), sent with every ``camera_every``-th frame (None: no camera view)
    camera: CameraView | None = None
    camera_every: int = 5
    _frames: int = 0
    _history: deque[TimeSpacePoints] = field(default_factory=deque)
    _sent: int = 0                       # history points a frame has carried so far
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def add_tracks(self, tracks: TracksArray) -> None:
        """A ``/i24/tracks`` message: the newest tracks, and a time-space point per track
        every ``history_every_s``."""
        if self.camera is not None:
            self.camera.add_tracks(tracks)
        with self._lock:
            self.tracks = tracks
            self.tracks_in += 1
            last = self._history[-1].stamp_ns if self._history else None
            if last is None or tracks.stamp_ns - last >= self.history_every_s * 1e9:
                centre = tracks.x + tracks.direction * tracks.length.astype(float) / 2
                self._history.append(TimeSpacePoints(int(tracks.stamp_ns),
                                                     tracks.ids.astype(np.int64), centre,
                                                     tracks.direction.astype(int)))
            while self._history and (tracks.stamp_ns - self._history[0].stamp_ns
                                     > self.history_s * 1e9):
                self._history.popleft()
                self._sent = max(0, self._sent - 1)

    def add_diagnostics(self, node: str, values: dict[str, str]) -> None:
        with self._lock:
            self.diagnostics[node] = dict(values)

    def add_homography(self, side: str, source: int) -> None:
        with self._lock:
            self.homography_sources[side] = HomographySource(source).name.lower()

    def history(self) -> dict[str, Any]:
        """The whole time-space history (a page's first message)."""
        with self._lock:
            return {"type": "history", "history_s": self.history_s,
                    "points": [p.as_json() for p in self._history]}

    def frame(self) -> dict[str, Any]:
        """One update: the newest tracks, the new time-space points, the health tables."""
        camera = None
        with self._lock:
            self._frames += 1
        if self.camera is not None and self._frames % self.camera_every == 0:
            camera = self.camera.frame()
        with self._lock:
            new = list(self._history)[self._sent:]
            self._sent = len(self._history)
            return {"type": "frame", "tracks_in": self.tracks_in, "camera": camera,
                    "tracks": _tracks_json(self.tracks) if self.tracks is not None else None,
                    "points": [p.as_json() for p in new],
                    "health": {k: dict(v) for k, v in sorted(self.diagnostics.items())},
                    "homographies": dict(sorted(self.homography_sources.items()))}

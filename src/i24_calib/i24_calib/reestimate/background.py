"""Background images: averages of a camera's frames over windows of ``window_s`` seconds
with ``overlap`` (seed App. 2.1: 1 minute, 50 %), computed streaming with running sums.

Moving vehicles blur away in the average; the road markings stay.  Frames come from a bag's
``sensor_msgs/CompressedImage`` topics or from a live subscription; a frame that does not
decode is skipped and counted, never fatal.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from i24_msgs_py.bag import BagReader
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import camera_of_topic

__all__ = ["Background", "BackgroundAccumulator", "BackgroundConfig", "backgrounds_from_bag",
           "decode_jpeg"]

_NS = 1_000_000_000


@dataclass(frozen=True)
class BackgroundConfig:
    """Window length (s), overlap fraction in [0, 1) and the least frames a window needs."""

    window_s: float = 60.0
    overlap: float = 0.5
    min_frames: int = 10

    def __post_init__(self) -> None:
        if not self.window_s > 0:
            raise I24Error(f"background window_s: must be > 0, got {self.window_s}")
        if not 0.0 <= self.overlap < 1.0:
            raise I24Error(f"background overlap: must be in [0, 1), got {self.overlap}")
        if self.min_frames < 1:
            raise I24Error(f"background min_frames: must be >= 1, got {self.min_frames}")

    @property
    def step_ns(self) -> int:
        return int(round(self.window_s * (1.0 - self.overlap) * _NS))

    @property
    def window_ns(self) -> int:
        return int(round(self.window_s * _NS))


@dataclass(frozen=True, eq=False)
class Background:
    """One window's mean frame.

    Attributes:
        camera_id: camera.  start_ns, end_ns: the window [start, end).
        image: (H, W, 3) uint8 BGR mean.  n_frames: frames averaged.
    """

    camera_id: str
    start_ns: int
    end_ns: int
    image: np.ndarray
    n_frames: int

    @property
    def center_ns(self) -> int:
        return (self.start_ns + self.end_ns) // 2


@dataclass
class BackgroundAccumulator:
    """Streaming averages for one camera: :meth:`add` frames in stamp order, get the windows
    that closed.  Windows start at multiples of ``step`` since the epoch, so every camera's
    windows line up and a lost first frame shifts nothing; a window holding fewer than
    ``min_frames`` frames (the first may start before the data) is dropped and counted."""

    camera_id: str
    config: BackgroundConfig = field(default_factory=BackgroundConfig)
    skipped: Counter = field(default_factory=Counter)
    _origin: int | None = None
    _shape: tuple[int, ...] | None = None
    _sums: dict[int, tuple[np.ndarray, int]] = field(default_factory=dict)
    _last_ns: int = -1
    _next_k: int = 0

    def add(self, stamp_ns: int, frame: np.ndarray) -> list[Background]:
        """Add one (H, W, 3) uint8 frame; return the backgrounds whose window ended before it."""
        if stamp_ns < self._last_ns:
            self.skipped["out_of_order"] += 1
            return []
        if self._origin is None:
            self._origin = stamp_ns - stamp_ns % self.config.step_ns
        if self._shape is None and frame.ndim == 3:
            self._shape = frame.shape
        if frame.shape != self._shape:  # every window of a camera has its first frame's size
            self.skipped["wrong_size"] += 1
            return []
        self._last_ns = stamp_ns
        done = self._close(lambda end: end <= stamp_ns)
        step, width = self.config.step_ns, self.config.window_ns
        k_hi = (stamp_ns - self._origin) // step
        for k in range(max(self._next_k, 0), k_hi + 1):  # open every window that has started
            self._sums.setdefault(k, (np.zeros(frame.shape, np.float32), 0))
        self._next_k = max(self._next_k, k_hi + 1)
        for k, (total, n) in list(self._sums.items()):
            start = self._origin + k * step
            if start <= stamp_ns < start + width:
                total += frame
                self._sums[k] = (total, n + 1)
        return done

    def flush(self) -> list[Background]:
        """Close every open window (the last ones may be shorter than ``window_s``)."""
        return self._close(lambda end: True)

    def _close(self, due) -> list[Background]:
        out: list[Background] = []
        if self._origin is None:   # nothing added yet
            return out
        step, width = self.config.step_ns, self.config.window_ns
        for k in sorted(self._sums):
            start = self._origin + k * step
            end = start + width
            if not due(end):
                continue
            total, n = self._sums.pop(k)
            if n < self.config.min_frames:
                self.skipped["short_window"] += 1
                continue
            mean = np.clip(total / n + 0.5, 0, 255).astype(np.uint8)
            out.append(Background(self.camera_id, start, min(end, self._last_ns + 1), mean, n))
        return out


def decode_jpeg(data: bytes | np.ndarray) -> np.ndarray | None:
    """(H, W, 3) uint8 BGR from JPEG/PNG bytes, or None if they do not decode."""
    buf = np.frombuffer(bytes(data), np.uint8) if not isinstance(data, np.ndarray) else data
    if buf.size == 0:
        return None
    img = cv2.imdecode(buf.astype(np.uint8, copy=False), cv2.IMREAD_COLOR)
    return img


def backgrounds_from_bag(bag: str | Path, camera_ids: Iterable[str] | None = None,
                         config: BackgroundConfig | None = None, progress: bool = True,
                         skipped: Counter | None = None) -> dict[str, list[Background]]:
    """Every camera's backgrounds from the ``/i24/<cam>/image/compressed`` topics of ``bag``.

    Frames that fail to decode are counted in ``skipped`` (``corrupt_jpeg``)."""
    reader = BagReader(bag)
    wanted = set(camera_ids) if camera_ids is not None else None
    topics = [t for t, ty in reader.topics().items()
              if ty == "sensor_msgs/msg/CompressedImage" and camera_of_topic(t)
              and (wanted is None or camera_of_topic(t) in wanted)]
    if not topics:
        raise I24Error(f"{bag}: no sensor_msgs/msg/CompressedImage camera topics"
                       + (f" for {', '.join(sorted(wanted))}" if wanted else ""))
    acc: dict[str, BackgroundAccumulator] = {}
    out: dict[str, list[Background]] = {}
    skipped = Counter() if skipped is None else skipped
    for raw, msg in tqdm(reader.read(topics), desc="backgrounds", unit="frame",
                         disable=not progress):
        cam = camera_of_topic(raw.topic)
        if cam is None:
            raise I24Error(f"{raw.topic}: not a per-camera image topic")
        frame = decode_jpeg(msg.data)
        if frame is None:
            skipped["corrupt_jpeg"] += 1
            continue
        a = acc.setdefault(cam, BackgroundAccumulator(cam, config or BackgroundConfig(),
                                                      skipped))
        stamp = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
        out.setdefault(cam, []).extend(a.add(stamp, frame))
    for cam, a in acc.items():
        out.setdefault(cam, []).extend(a.flush())
    return out


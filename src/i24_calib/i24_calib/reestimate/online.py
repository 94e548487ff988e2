"""The streaming (causal) estimator of one camera: frames in, ``ONLINE`` homography records
out, as each background closes.  ROS-free core of ``i24-homography-estimator``.

The first background is the reference frame.  Each later one goes through SIFT-FLANN and
lane-marking rediscovery (:class:`~i24_calib.reestimate.pipeline.SideTracker`); an accepted
instant feeds the side's :class:`OnlineSmoother`, which predicts the homography for every
``step_s`` bin until the next background is due.  Same records as ``i24-calib reestimate
--method online`` on the same frames.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from i24_calib.calibration import CameraSide
from i24_calib.reestimate.background import Background, BackgroundAccumulator
from i24_calib.reestimate.pipeline import ReestimationConfig, SideTracker
from i24_calib.reestimate.series import records
from i24_calib.reestimate.smoothing import LocalFrame, OnlineSmoother
from i24_msgs_py.arrays import HomographyRecord, HomographySource
from i24_msgs_py.errors import I24Error

__all__ = ["OnlineCameraEstimator"]

_NS = 1_000_000_000


class OnlineCameraEstimator:
    """All sides of one camera.  :meth:`add_frame` returns the records to publish."""

    def __init__(self, camera_id: str, sides: Sequence[CameraSide],
                 config: ReestimationConfig | None = None) -> None:
        if not sides:
            raise I24Error(f"camera {camera_id}: no camera-sides in the calibration")
        self.camera_id = camera_id
        self.config = config or ReestimationConfig()
        self.sides = [s for s in sides if s.valid]
        self.counts: Counter = Counter()
        self.last_error = ""  # why the latest reference frame was refused, if one was
        self.accumulator = BackgroundAccumulator(camera_id, self.config.online_background,
                                                 self.counts)
        self._trackers: dict[str, SideTracker] = {}
        self._smoothers = {s.name: OnlineSmoother(self.config.smoothing, LocalFrame.from_points(
            s.image_pts, s.state_pts) if s.image_pts is not None and s.state_pts is not None
            else LocalFrame.identity())
            for s in self.sides}

    def add_frame(self, stamp_ns: int, frame: np.ndarray) -> list[HomographyRecord]:
        """Add one decoded frame; records for every background that closed with it."""
        out: list[HomographyRecord] = []
        for bg in self.accumulator.add(stamp_ns, frame):
            out.extend(self.add_background(bg))
        return out

    def flush(self) -> list[HomographyRecord]:
        """Records of the windows still open (at the end of the stream)."""
        out: list[HomographyRecord] = []
        for bg in self.accumulator.flush():
            out.extend(self.add_background(bg))
        return out

    def add_background(self, bg: Background) -> list[HomographyRecord]:
        self.counts["backgrounds"] += 1
        out: list[HomographyRecord] = []
        for side in self.sides:
            tracker = self._trackers.get(side.name)
            if tracker is None:
                try:
                    tracker = self._trackers[side.name] = SideTracker(side, bg, self.config)
                except I24Error as exc:  # a blank first frame: try the next as reference
                    self.counts["no_reference"] += 1
                    self.last_error = str(exc)
                    continue
            before = Counter(tracker.out.rejected)
            est = tracker.process(bg)
            if est is None:
                for reason, n in (tracker.out.rejected - before).items():
                    self.counts[f"rejected_{reason}"] += n
                continue
            self.counts["instants"] += 1
            smoother = self._smoothers[side.name]
            smoother.add(est.stamp_ns / _NS, est.h)
            bins = smoother.predict(bg.end_ns, self.config.online_background.step_ns)
            starts = [t for t, _ in bins] + [0]
            out.extend(records(side, np.array([h for _, h in bins]).reshape(-1, 3, 3),
                               [(starts[i], starts[i + 1]) for i in range(len(bins))],
                               HomographySource.ONLINE))
        return out

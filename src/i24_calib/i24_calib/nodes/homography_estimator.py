"""``i24-homography-estimator``: online (causal) homography re-estimation in the graph.

Subscribes each camera's ``/i24/<cam>/image/compressed``, keeps running background sums,
and whenever a background closes re-estimates that camera's homographies (SIFT-FLANN,
lane-marking rediscovery, causal smoothing) and publishes ``ONLINE`` records on the latched
``/i24/homography`` topic, where the projector and the homography service pick them up.
Frames that do not decode, and instants that fail a sanity limit, are dropped and counted on
/diagnostics.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_calib.calibration import Calibration
from i24_calib.reestimate.background import BackgroundConfig, decode_jpeg
from i24_calib.reestimate.online import OnlineCameraEstimator
from i24_calib.reestimate.pipeline import ReestimationConfig
from i24_calib.reestimate.smoothing import SmoothingConfig
from i24_msgs.msg import Homography
from i24_msgs_py.arrays import HomographyRecord
from i24_msgs_py.convert import stamp_to_ns, to_msg
from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, declare, run_node
from i24_msgs_py.topics import HOMOGRAPHY_TOPIC, QosKind, image_topic, qos_profile

__all__ = ["HomographyEstimator", "main"]

_FRAME_QUEUE = 1000


class HomographyEstimator(Node):
    def __init__(self, name: str = "homography_estimator", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        folder = declare(self, "calibration", "", "reference calibration with labeled points")
        cameras = declare(self, "cameras", [""], "camera ids (default: every camera)")
        config = self._config()
        if not folder:
            raise ParameterError(f"node {self.get_name()}: parameter 'calibration' is required")
        cal = Calibration.load(folder)
        self.diag = Diagnostics(self)
        self.estimators: dict[str, OnlineCameraEstimator] = {}
        for cam in [c for c in cameras if c] or cal.camera_ids:
            sides = [s for s in cal.sides.values() if s.camera_id == cam]
            try:
                self.estimators[cam] = OnlineCameraEstimator(cam, sides, config)
            except I24Error as exc:
                raise ParameterError(f"node {self.get_name()}: cameras: {exc}") from None
        best_effort = declare(self, "best_effort", False, "subscribe images best effort "
                              "(for camera drivers that publish so); default reliable")
        self.pub = self.create_publisher(Homography, HOMOGRAPHY_TOPIC,
                                         qos_profile(QosKind.LATCHED))
        qos = qos_profile(QosKind.SENSOR if best_effort else QosKind.STREAM)
        qos.depth = _FRAME_QUEUE
        for cam in self.estimators:
            self.create_subscription(CompressedImage, image_topic(cam), self.on_image, qos)
        self.get_logger().info(f"re-estimating {len(self.estimators)} cameras online")

    def _config(self) -> ReestimationConfig:
        """Parameters over the defaults of :class:`ReestimationConfig` (invalid -> error)."""
        d = ReestimationConfig()
        b, m = d.online_background, d.smoothing
        try:
            bg = BackgroundConfig(
                window_s=declare(self, "window_s", b.window_s, "background window (s)",
                                 (0.5, 3600.0)),
                overlap=declare(self, "overlap", b.overlap, "background overlap", (0.0, 0.95)),
                min_frames=declare(self, "min_frames", b.min_frames, "frames a background "
                                   "needs", (1, 100000)))
            sm = SmoothingConfig(
                step_s=declare(self, "step_s", m.step_s, "spacing of published records (s)",
                               (0.1, 3600.0)),
                window_s=declare(self, "smoothing_window_s", m.window_s, "smallest smoothing "
                                 "half-width (s)", (1.0, 3600.0)),
                min_support=declare(self, "min_support", m.min_support, "instants a smoothing "
                                    "window must hold", (1, 1000)),
                degree=declare(self, "degree", m.degree, "0 = Gaussian mean, 1 = local line",
                               (0, 1)))
        except I24Error as exc:
            raise ParameterError(f"node {self.get_name()}: {exc}") from None
        return ReestimationConfig(online_background=bg, smoothing=sm)

    def on_image(self, msg: CompressedImage) -> None:
        self.diag.count("frames_in")
        est = self.estimators.get(msg.header.frame_id)
        if est is None:
            self.diag.count("frames_unknown_camera")
            return
        frame = decode_jpeg(msg.data)
        if frame is None:
            self.diag.count("frames_corrupt")
            return
        self._publish(est, est.add_frame(stamp_to_ns(msg.header.stamp), frame))

    def _publish(self, est: OnlineCameraEstimator, recs: list[HomographyRecord]) -> None:
        for rec in recs:
            self.pub.publish(to_msg(rec))
        self.diag.count("records_out", len(recs))
        for key, n in est.counts.items():
            self.diag.counts[f"{est.camera_id}_{key}"] = n

    def flush(self) -> None:
        """On shutdown: the windows still open become backgrounds too (nothing is lost)."""
        for est in self.estimators.values():
            self._publish(est, est.flush())


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-homography-estimator", HomographyEstimator, argv,
                    on_shutdown=HomographyEstimator.flush)


if __name__ == "__main__":
    sys.exit(main())

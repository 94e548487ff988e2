"""``i24-homography-estimator``: online (causal) homography re-estimation in the graph.

Subscribes each camera's ``/i24/<cam>/image/compressed``, keeps running background sums,
and whenever a background closes re-estimates that camera's homographies (SIFT-FLANN,
lane-marking rediscovery, causal smoothing) and publishes ``ONLINE`` records on the latched
``/i24/homography`` topic, where the projector and the homography service pick them up.
Frames that do not decode, and instants that fail a sanity limit, are dropped and counted on
/diagnostics.  Parameters: :mod:`i24_calib.estimator_params` (defaults and schema in
``config/`` and ``schema/``).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from i24_calib.calibration import Calibration
from i24_calib.estimator_params import NODE_NAME, EstimatorSettings
from i24_calib.reestimate.background import decode_jpeg
from i24_calib.reestimate.online import OnlineCameraEstimator
from i24_msgs.msg import Homography
from i24_msgs_py.arrays import HomographyRecord
from i24_msgs_py.convert import stamp_to_ns, to_msg
from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import HOMOGRAPHY_TOPIC, QosKind, image_topic, qos_profile

__all__ = ["HomographyEstimator", "main"]

_FRAME_QUEUE = 1000


class HomographyEstimator(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = p = declare_settings(self, EstimatorSettings)
        try:
            config = p.reestimation_config()
        except I24Error as exc:
            raise ParameterError(f"node {self.get_name()}: {exc}") from None
        folder = p.calibration
        if not folder:
            raise ParameterError(f"node {self.get_name()}: parameter 'calibration' is required")
        cal = Calibration.load(folder)
        self.diag = Diagnostics(self)
        self.estimators: dict[str, OnlineCameraEstimator] = {}
        for cam in p.cameras or cal.camera_ids:
            sides = [s for s in cal.sides.values() if s.camera_id == cam]
            try:
                self.estimators[cam] = OnlineCameraEstimator(cam, sides, config)
            except I24Error as exc:
                raise ParameterError(f"node {self.get_name()}: cameras: {exc}") from None
        self.pub = self.create_publisher(Homography, HOMOGRAPHY_TOPIC,
                                         qos_profile(QosKind.LATCHED))
        qos = qos_profile(QosKind.SENSOR if p.best_effort else QosKind.STREAM)
        qos.depth = _FRAME_QUEUE
        for cam in self.estimators:
            self.create_subscription(CompressedImage, image_topic(cam), self.on_image, qos)
        self.get_logger().info(f"re-estimating {len(self.estimators)} cameras online")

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

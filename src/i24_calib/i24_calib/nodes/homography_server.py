"""``i24-homography-server``: serves each camera-side's homography valid at a stamp.

Loads the reference calibration (a calibration folder) and any homography series bags
(``series``: bags with ``Homography`` messages, e.g. from ``i24-calib reestimate``), answers
``/i24/get_homography`` with the fallback order dynamic -> online -> static -> sift ->
reference, and publishes every record latched (transient local) on ``/i24/homography``.
Records other nodes publish there (``i24-homography-estimator``'s ``ONLINE`` updates) join
the store, so the service answers with them too.  Parameters: :mod:`i24_calib.server_params`
(defaults and schema in ``config/`` and ``schema/``).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node

from i24_calib.calibration import Calibration
from i24_calib.homography_store import HomographyStore
from i24_calib.server_params import NODE_NAME, ServerSettings
from i24_msgs.msg import Homography
from i24_msgs.srv import GetHomography
from i24_msgs_py.bag import BagReader
from i24_msgs_py.convert import from_msg, stamp_to_ns, to_msg
from i24_msgs_py.nodes.node_tools import Diagnostics, ParameterError, run_node
from i24_msgs_py.nodes.settings_params import declare_settings
from i24_msgs_py.topics import GET_HOMOGRAPHY_SERVICE, HOMOGRAPHY_TOPIC, QosKind, qos_profile

__all__ = ["HomographyServer", "main"]


class HomographyServer(Node):
    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.settings = declare_settings(self, ServerSettings)
        folder = self.settings.calibration
        if not folder:
            raise ParameterError(f"node {self.get_name()}: parameter 'calibration' is required")
        self.store = HomographyStore.with_reference(Calibration.load(folder))
        for bag in self.settings.series:
            self.store.add(r for _, r in BagReader(bag).arrays([HOMOGRAPHY_TOPIC]))
        self.diag = Diagnostics(self)
        self.pub = self.create_publisher(Homography, HOMOGRAPHY_TOPIC,
                                         qos_profile(QosKind.LATCHED))
        for rec in self.store.records():
            self.pub.publish(to_msg(rec))
        self.create_subscription(Homography, HOMOGRAPHY_TOPIC, self.on_homography,
                                 qos_profile(QosKind.LATCHED))
        self.create_service(GetHomography, GET_HOMOGRAPHY_SERVICE, self.on_request)
        self.get_logger().info(f"serving {len(self.store.sides)} camera-sides")

    def on_homography(self, msg: Homography) -> None:
        """A record from the topic (ours echoed back, or another node's update)."""
        self.store.add([from_msg(msg)])
        self.diag.count("records_in")

    def on_request(self, request: GetHomography.Request,
                   response: GetHomography.Response) -> GetHomography.Response:
        self.diag.count("requests")
        found = self.store.lookup(request.camera_id, int(request.direction),
                                  stamp_to_ns(request.stamp))
        response.found = found.record is not None
        response.reason = found.reason
        if found.record is not None:
            response.homography = to_msg(found.record)
        else:
            self.diag.count("not_found")
        return response


def main(argv: Sequence[str] | None = None) -> int:
    return run_node("i24-homography-server", HomographyServer, argv)


if __name__ == "__main__":
    sys.exit(main())

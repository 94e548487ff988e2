"""A test publisher: ``std_msgs/String`` "SEQ WALL_NS" on a topic at a rate, until a signal.

Run as ``python ticker.py TOPIC HZ``; prints ``ticking`` once its publisher exists.  Each
message carries its sequence number and ``time.time_ns()`` at publication, so a test can tell
which messages a killed recorder should have kept.
"""

from __future__ import annotations

import signal
import sys
import time

import rclpy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from i24_msgs_py.env import configure_ros_environment


def main() -> int:
    topic, hz = sys.argv[1], float(sys.argv[2])
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    configure_ros_environment()
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("ticker")
    pub = node.create_publisher(String, topic, 100)
    print("ticking", flush=True)
    seq, start = 0, time.monotonic()
    while not stop:
        pub.publish(String(data=f"{seq} {time.time_ns()}"))
        seq += 1
        time.sleep(max(0.0, start + seq / hz - time.monotonic()))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

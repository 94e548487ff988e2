"""Process environment defaults for ROS 2: discovery stays on loopback unless the user chose.

Every entry point of the project calls :func:`configure_ros_environment` before ``rclpy.init``.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping

__all__ = ["DISCOVERY_RANGE_VAR", "configure_ros_environment"]

DISCOVERY_RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"


def configure_ros_environment(environ: MutableMapping[str, str] | None = None) -> None:
    """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` where the environment does not set it.

    Args:
        environ: the mapping to change; ``os.environ`` by default (also what child processes
            inherit).
    """
    env = os.environ if environ is None else environ
    env.setdefault(DISCOVERY_RANGE_VAR, "LOCALHOST")

"""Look up rclpy message classes by type name and adapt QoS to the publishers of a topic."""

from __future__ import annotations

import importlib
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from i24_msgs_py.errors import UnknownTypeError
from i24_msgs_py.topics import QosKind, qos_profile

__all__ = ["adapted_subscription_qos", "message_class"]


def message_class(msgtype: str) -> type:
    """The rosidl Python class of ``pkg/msg/Name`` (e.g. ``sensor_msgs/msg/CompressedImage``).

    Raises:
        UnknownTypeError: the package is not installed or has no such message.
    """
    try:
        pkg, kind, name = msgtype.split("/")
        module = importlib.import_module(f"{pkg}.{kind}")
        return getattr(module, name)
    except (ValueError, ImportError, AttributeError):
        raise UnknownTypeError(msgtype) from None


def adapted_subscription_qos(node: Node, topic: str) -> Any:
    """A keep-all QoS that matches every current publisher of ``topic`` (as rosbag2 does).

    Reliable only if all publishers are reliable; transient local only if all are.
    """
    qos: QoSProfile = qos_profile(QosKind.RECORD)
    infos = node.get_publishers_info_by_topic(topic)
    if infos and any(i.qos_profile.reliability != ReliabilityPolicy.RELIABLE for i in infos):
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
    if infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                     for i in infos):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos

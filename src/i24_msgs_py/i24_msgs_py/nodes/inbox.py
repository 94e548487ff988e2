"""Serialized messages of many subscriptions, handled in batches.

A node that takes thousands of small messages a second pays for each callback and each
message object.  :class:`RawInbox` subscribes its topics with ``raw=True`` (the callback
gets the CDR bytes: no message object is built), only appends them, and hands everything
gathered to one ``on_batch`` call: every ``period_s`` (a timer), or at once when
``max_messages`` are waiting.  The batch keeps the arrival order, so each topic's messages
stay in their order.  Decoding and the vectorized work are the handler's
(:mod:`i24_msgs_py.cdr` decodes without containers).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rclpy.node import Node

from i24_msgs_py.errors import ConfigError

__all__ = ["RawInbox"]


class RawInbox:
    """Raw subscriptions to ``topics`` (one message type, one QoS), batched.

    Args:
        on_batch: called with ``[(topic index, bytes), ...]`` in arrival order.
        period_s: the longest a message waits for its batch (plus the handler's time).
        max_messages: a batch this large is handled at once, from the callback.
    """

    def __init__(self, node: Node, msg_type: Any, topics: Sequence[str], qos: Any,
                 on_batch: Callable[[list[tuple[int, bytes]]], None], period_s: float,
                 max_messages: int) -> None:
        if period_s <= 0 or max_messages < 1:
            raise ConfigError(f"RawInbox: period_s ({period_s}) must be > 0 and max_messages "
                              f"({max_messages}) >= 1")
        self.on_batch = on_batch
        self.max_messages = int(max_messages)
        self.pending: list[tuple[int, bytes]] = []
        self.batches = 0
        self.subscriptions = [
            node.create_subscription(msg_type, topic, self._receiver(k), qos, raw=True)
            for k, topic in enumerate(topics)]
        self.timer = node.create_timer(period_s, self.drain)

    def _receiver(self, index: int) -> Callable[[bytes], None]:
        def receive(data: bytes) -> None:
            self.pending.append((index, data))
            if len(self.pending) >= self.max_messages:
                self.drain()
        return receive

    def drain(self) -> None:
        """Hand what is waiting to ``on_batch`` (nothing if empty)."""
        if not self.pending:
            return
        batch, self.pending = self.pending, []
        self.batches += 1
        self.on_batch(batch)

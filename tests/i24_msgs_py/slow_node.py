"""A test node run through ``run_node`` that is slow where real nodes can be: its construction
waits (``construct``: prints ``constructing``, then up to 600 s) or its ``on_shutdown`` does
(``shutdown``: prints ``shutting down``, then up to 600 s).  Run as
``python slow_node.py construct|shutdown``."""

from __future__ import annotations

import sys
import time

from rclpy.node import Node

from i24_msgs_py.nodes.node_tools import run_node


class SlowNode(Node):
    def __init__(self, slow_construction: bool) -> None:
        super().__init__("slow_node")
        print("constructing", flush=True)
        if slow_construction:
            time.sleep(600)
        # said from the executor's first turn: a signal after it finds the node spinning,
        # not still in run_node's start-up (executor construction)
        self._spun = self.create_timer(0.01, self._say_spinning)

    def _say_spinning(self) -> None:
        self._spun.cancel()
        print("spinning", flush=True)


def _slow_shutdown(_node: Node) -> None:
    print("shutting down", flush=True)
    time.sleep(600)


if __name__ == "__main__":
    mode = sys.argv[1]
    sys.exit(run_node("slow-node", lambda: SlowNode(mode == "construct"), argv=["slow"],
                      on_shutdown=_slow_shutdown if mode == "shutdown" else None))

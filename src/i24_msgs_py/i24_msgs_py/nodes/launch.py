"""``i24-launch FILE.yaml [name:=value ...]``: start the graph of a launch file.

Each node runs as its own process (``--compose``: the ROS nodes in this one process on a
MultiThreadedExecutor, other executables still as processes).  The launcher waits until
every node is on the graph, forwards SIGINT / SIGTERM for a clean shutdown (nodes close
their bags), and exits non-zero when a node dies, unless the node has ``respawn: true``, in
which case it is restarted.  ``ros2 launch`` cannot be installed from PyPI; this follows its
YAML format and conventions.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error
from i24_msgs_py.launch_file import NodeSpec, load_launch_file
from i24_msgs_py.nodes.node_tools import stop_on_signals

__all__ = ["Launcher", "main"]

BIN = Path(sys.executable).parent
_STOP_TIMEOUT_S = 15.0


class Launcher:
    """Starts, watches and stops the processes of a launch file."""

    def __init__(self, specs: Sequence[NodeSpec], ready_timeout_s: float = 60.0) -> None:
        self.specs = list(specs)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.ready_timeout_s = ready_timeout_s
        self.stopping = False
        self.failed: list[str] = []

    def start(self, spec: NodeSpec) -> None:
        exe = BIN / spec.executable
        if not exe.exists():
            raise I24Error(f"node {spec.name}: no executable {spec.executable} in {BIN}")
        self.procs[spec.name] = subprocess.Popen(spec.command(BIN), env=os.environ)

    def wait_ready(self) -> None:
        """Block until every ROS node name is on the graph (or one exits, or timeout)."""
        import rclpy

        rclpy.init(args=[])
        node = rclpy.create_node("i24_launcher")
        try:
            deadline = time.monotonic() + self.ready_timeout_s
            wanted = {s.name for s in self.specs}
            while time.monotonic() < deadline:
                self.check()
                names = set(node.get_node_names())
                if wanted <= names:
                    return
                time.sleep(0.2)
            missing = sorted(wanted - set(node.get_node_names()))
            raise I24Error(f"nodes not up after {self.ready_timeout_s:.0f} s: "
                           f"{', '.join(missing)}")
        finally:
            node.destroy_node()
            rclpy.try_shutdown()

    def check(self) -> None:
        """Respawn or report nodes that exited."""
        for spec in self.specs:
            proc = self.procs.get(spec.name)
            if proc is None or proc.poll() is None or self.stopping:
                continue
            code = proc.returncode
            if spec.respawn:
                print(f"i24-launch: node {spec.name} exited ({code}); respawning",
                      file=sys.stderr)
                time.sleep(spec.respawn_delay)
                self.start(spec)
            else:
                self.failed.append(spec.name)
                raise I24Error(f"node {spec.name} died (exit code {code})")

    def stop(self) -> None:
        """SIGINT every process, wait, then kill what is left."""
        self.stopping = True
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + _STOP_TIMEOUT_S
        for proc in self.procs.values():
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()

    def run(self) -> int:
        stopped = stop_on_signals()
        try:
            for spec in self.specs:
                self.start(spec)
            self.wait_ready()
            print(f"i24-launch: {len(self.specs)} nodes up: "
                  f"{', '.join(s.name for s in self.specs)}", flush=True)
            while not stopped():
                self.check()
                time.sleep(0.1)
        finally:
            self.stop()
        return 0


def _compose(specs: Sequence[NodeSpec]) -> int:
    """The ROS nodes in one process; other executables as child processes."""
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from i24_msgs_py.nodes.registry import NODE_CLASSES

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # not our argv
    others = [s for s in specs if s.executable not in NODE_CLASSES]
    launcher = Launcher(others)
    stopped = stop_on_signals()
    executor = MultiThreadedExecutor()
    nodes = []
    try:
        for spec in specs:
            if spec.executable in NODE_CLASSES:
                overrides = [Parameter(k, value=v) for k, v in spec.parameters.items()]
                node = NODE_CLASSES[spec.executable]()(spec.name, parameter_overrides=overrides)
                nodes.append(node)
                executor.add_node(node)
        for spec in others:
            launcher.start(spec)
        print(f"i24-launch --compose: {len(nodes)} nodes in-process, {len(others)} processes",
              flush=True)
        while not stopped():
            executor.spin_once(timeout_sec=0.05)
            launcher.check()
        for node in nodes:
            if hasattr(node, "flush"):
                node.flush()
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
    finally:
        launcher.stop()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _main(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog="i24-launch", description=__doc__.split("\n\n")[0])
    p.add_argument("file", type=Path)
    p.add_argument("overrides", nargs="*", help="arg overrides, name:=value")
    p.add_argument("--compose", action="store_true", help="all ROS nodes in one process")
    args = p.parse_args(argv)
    overrides = {}
    for item in args.overrides:
        if ":=" not in item:
            raise I24Error(f"override {item!r} is not name:=value")
        key, value = item.split(":=", 1)
        overrides[key] = value
    specs = load_launch_file(args.file, overrides)
    return _compose(specs) if args.compose else Launcher(specs).run()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-launch``."""
    return run_cli("i24-launch", _main, argv)


if __name__ == "__main__":
    sys.exit(main())

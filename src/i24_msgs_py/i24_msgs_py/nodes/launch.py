"""``i24-launch FILE.yaml [name:=value ...]``: start the graph of a launch file.

Each node runs as its own process (``--compose``: the ROS nodes in this one process on one
executor, ``--executor``, the EventsExecutor by default; other executables still as
processes).  The launcher waits until
every node is on the graph, forwards SIGINT / SIGTERM for a clean shutdown (nodes close
their bags), and exits non-zero when a node dies, unless the node has ``respawn: true``, in
which case it is restarted.  ``ros2 launch`` cannot be installed from PyPI; this follows its
YAML format and conventions.

Signals: the first SIGINT / SIGTERM, at any moment (also while waiting for the nodes), is
forwarded to every node as SIGINT (to a node still starting up once its handlers are in,
at most 5 s later); a second one as SIGTERM (the nodes' second signal: they
stop at once, the recorder closes its bag without draining); what is still alive after
15 s is killed.  Each node runs in its own process group (a terminal's Ctrl-C reaches the
launcher only, which forwards it once) with a parent-death signal (Linux ``prctl``): if the
launcher is killed, even by SIGKILL, every node gets SIGTERM and stops as on a signal (the
recorder drains and closes its bag), so nothing is orphaned.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from i24_msgs_py.cli import run_cli
from i24_msgs_py.errors import I24Error
from i24_msgs_py.launch_file import NodeSpec, load_launch_file
from i24_msgs_py.nodes.executors import DEFAULT_EXECUTOR, EXECUTORS
from i24_msgs_py.signals import StopSignals, install_stop_signals

__all__ = ["Launcher", "main"]

BIN = Path(sys.executable).parent
_STOP_TIMEOUT_S = 15.0
_URGENT_TIMEOUT_S = 5.0
_READY_WAIT_S = 5.0   # at most this long a node's first signal waits for its handlers
_PR_SET_PDEATHSIG = 1


def death_signal_setup(sig: int = signal.SIGTERM) -> Callable[[], None] | None:
    """A ``preexec_fn`` that makes the child get ``sig`` when this process dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``, kept across ``exec``); None where there is no ``prctl``.

    The death signal follows the thread that starts the child: start nodes from the main
    thread.  libc is looked up here, so the child only makes the call."""
    if not sys.platform.startswith("linux"):
        return None
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong,
                      ctypes.c_ulong]
    parent, number = os.getpid(), int(sig)

    def setup() -> None:
        prctl(_PR_SET_PDEATHSIG, number, 0, 0, 0)
        if os.getppid() != parent:  # the launcher died before the prctl took effect
            os.kill(os.getpid(), number)

    return setup


def handles_stop_signals(pid: int) -> bool:
    """Whether process ``pid`` catches SIGTERM (an i24 tool once its handlers are in: see
    :mod:`i24_msgs_py.signals`); True where ``/proc`` does not tell (then do not wait)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            caught = next(int(line.split()[1], 16) for line in f if line.startswith("SigCgt:"))
    except (OSError, StopIteration, ValueError, IndexError):
        return True
    return bool(caught & (1 << (signal.SIGTERM - 1)))


class Launcher:
    """Starts, watches and stops the processes of a launch file."""

    def __init__(self, specs: Sequence[NodeSpec], ready_timeout_s: float = 60.0,
                 stop: StopSignals | None = None) -> None:
        self.specs = list(specs)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.ready_timeout_s = ready_timeout_s
        self.signals = stop or install_stop_signals(hard_second=False)
        self.stopping = False
        self.failed: list[str] = []
        self._child_setup = death_signal_setup()

    def start(self, spec: NodeSpec) -> None:
        """Start one node: its own process group, SIGTERM when the launcher dies."""
        exe = BIN / spec.executable
        if not exe.exists():
            raise I24Error(f"node {spec.name}: no executable {spec.executable} in {BIN}")
        self.procs[spec.name] = subprocess.Popen(
            spec.command(BIN), env=os.environ, process_group=0,
            preexec_fn=self._child_setup)

    def wait_ready(self) -> bool:
        """Block until every ROS node name is on the graph (or one exits, or timeout); False
        if a stop signal came first."""
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        context = rclpy.Context()
        rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("i24_launcher", context=context)
        try:
            deadline = time.monotonic() + self.ready_timeout_s
            wanted = {s.name for s in self.specs}
            while time.monotonic() < deadline:
                self.check()
                if wanted <= set(node.get_node_names()):
                    return True
                if self.signals.sleep(0.2):
                    return False
            missing = sorted(wanted - set(node.get_node_names()))
            raise I24Error(f"nodes not up after {self.ready_timeout_s:.0f} s: "
                           f"{', '.join(missing)}")
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=context)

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

    def _alive(self) -> list[subprocess.Popen[bytes]]:
        return [p for p in self.procs.values() if p.poll() is None]

    def stop(self) -> None:
        """SIGINT every process (once it handles signals: a node still importing would die of
        a traceback) and wait; on a second signal to the launcher SIGTERM them (they stop at
        once); kill what is left after the timeout."""
        self.stopping = True
        start = time.monotonic()
        deadline, unsent, escalated = start + _STOP_TIMEOUT_S, self._alive(), False
        while self._alive() and time.monotonic() < deadline:
            ready = time.monotonic() - start >= _READY_WAIT_S
            for proc in [p for p in unsent if ready or handles_stop_signals(p.pid)]:
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
                unsent.remove(proc)
            if self.signals.urgent and not escalated:
                for proc in self._alive():
                    proc.send_signal(signal.SIGTERM)
                escalated, unsent = True, []
                deadline = min(deadline, time.monotonic() + _URGENT_TIMEOUT_S)
            time.sleep(0.02)
        for proc in self._alive():
            proc.kill()
            proc.wait()

    def run(self) -> int:
        try:
            for spec in self.specs:
                if self.signals.requested:
                    break
                self.start(spec)
            if not self.signals.requested and self.wait_ready():
                print(f"i24-launch: {len(self.specs)} nodes up: "
                      f"{', '.join(s.name for s in self.specs)}", flush=True)
            while not self.signals.requested:
                self.check()
                self.signals.sleep(0.1)
        finally:
            self.stop()
        return 130 if self.signals.urgent else 0


def _compose(specs: Sequence[NodeSpec], executor_name: str) -> int:
    """The ROS nodes in one process on one executor; other executables as child
    processes."""
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from i24_msgs_py.nodes.executors import make_executor
    from i24_msgs_py.nodes.registry import NODE_CLASSES

    stop = install_stop_signals(hard_second=False)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # not our argv
    others = [s for s in specs if s.executable not in NODE_CLASSES]
    launcher = Launcher(others, stop=stop)
    executor = make_executor(executor_name)
    nodes = []
    try:
        with stop.interrupting():
            for spec in specs:
                if spec.executable in NODE_CLASSES:
                    overrides = [Parameter(k, value=v) for k, v in spec.parameters.items()]
                    node = NODE_CLASSES[spec.executable]()(spec.name,
                                                           parameter_overrides=overrides)
                    nodes.append(node)
                    executor.add_node(node)
            for spec in others:
                launcher.start(spec)
        print(f"i24-launch --compose: {len(nodes)} nodes up in-process, {len(others)} "
              "processes", flush=True)   # "nodes up", as the launcher's ready line
        while not stop.requested:
            executor.spin_once(timeout_sec=0.05)
            launcher.check()
        for node in nodes:
            if hasattr(node, "flush") and not stop.urgent:
                node.flush()
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
    finally:
        launcher.stop()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 130 if stop.urgent else 0


def _main(argv: Sequence[str] | None) -> int:
    p = argparse.ArgumentParser(prog="i24-launch", description=__doc__.split("\n\n")[0])
    p.add_argument("file", type=Path)
    p.add_argument("overrides", nargs="*", help="arg overrides, name:=value")
    p.add_argument("--compose", action="store_true", help="all ROS nodes in one process")
    p.add_argument("--executor", choices=EXECUTORS, default=DEFAULT_EXECUTOR,
                   help="the composed process's executor (default: %(default)s)")
    args = p.parse_args(argv)
    overrides = {}
    for item in args.overrides:
        if ":=" not in item:
            raise I24Error(f"override {item!r} is not name:=value")
        key, value = item.split(":=", 1)
        overrides[key] = value
    specs = load_launch_file(args.file, overrides)
    return _compose(specs, args.executor) if args.compose else Launcher(specs).run()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-launch``: the signal handlers go in before anything else."""
    install_stop_signals(hard_second=False)
    return run_cli("i24-launch", _main, argv)


if __name__ == "__main__":
    sys.exit(main())

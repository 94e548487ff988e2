"""A deployment rehearsed on one machine: each host a network namespace.

:class:`Rehearsal` starts ``i24-deploy DEPLOYMENT --host NAME --start`` inside each host's
namespace (:class:`~i24_deploy.netns.NamespaceNetwork`; the deployment's addresses must be
the network's), waits until every host's nodes are up and every link of the graph is
matched across the hosts (:func:`graph_links`), replays a scenario bag as the camera hosts'
source, and stops the hosts (their recorders close their bags).  The multi-host test and
``bench/bench_multihost.py`` run the graph this way.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from i24_deploy.deployment import Deployment, load_deployment
from i24_deploy.netns import NamespaceNetwork
from i24_deploy.plan import host_environment, play_command
from i24_msgs_py.errors import I24Error
from i24_msgs_py.topics import ROADWAY_BOXES_TOPIC, TRACKS_TOPIC, shard_tracks_topic

__all__ = ["Link", "Rehearsal", "graph_links", "with_addresses"]

BIN = Path(sys.executable).parent
_TICK = os.sysconf("SC_CLK_TCK")
_CHECK = """
import sys
from i24_msgs_py.nodes.node_tools import wait_for_subscriptions as wait
links = {links!r}
ok = all(wait([t], {timeout}, 0.0, subscribers=s, publishers=p) for t, s, p in links)
sys.exit(0 if ok and wait([links[-1][0]], 5, {settle}) else 1)
"""


@dataclass(frozen=True)
class Link:
    """A topic and the endpoints it has once the whole graph is up."""

    topic: str
    subscribers: int
    publishers: int


def graph_links(dep: Deployment) -> list[Link]:
    """Every cross-host link of the graph: roadway boxes (camera hosts' projectors to the
    trackers and recorders), each shard's tracks (to the merger and recorders), and the
    tracks (to the recorders)."""
    recorders = sum(1 for h in dep.hosts if h.record)
    trackers = len(dep.shards)
    cameras = sum(1 for h in dep.hosts if h.cameras)
    links = [Link(ROADWAY_BOXES_TOPIC, trackers + recorders, cameras)]
    if dep.sharded:
        links += [Link(shard_tracks_topic(s.name), 1 + recorders, 1) for s in dep.shards]
    if recorders:
        links.append(Link(TRACKS_TOPIC, recorders, 1))
    return links


def with_addresses(doc: dict[str, Any], net: NamespaceNetwork) -> dict[str, Any]:
    """The deployment document with each host's address the network's."""
    hosts = {name: {**body, "address": net.addresses[name]}
             for name, body in doc["hosts"].items()}
    return {**doc, "hosts": hosts}


class Rehearsal:
    """The hosts of the deployment file ``path`` on the namespaces of ``net``."""

    def __init__(self, path: str | Path, net: NamespaceNetwork) -> None:
        self.path = Path(path)
        self.dep = load_deployment(self.path)
        self.net = net
        missing = [h.name for h in self.dep.hosts if h.name not in net.addresses]
        if missing:
            raise I24Error(f"{self.path}: host(s) {', '.join(missing)} not in the network")
        self.procs: dict[str, subprocess.Popen[str]] = {}

    def env(self, host: str) -> dict[str, str]:
        """The environment of a process of ``host`` (this one's plus the host's ROS)."""
        return {**os.environ, **host_environment(self.dep, host)}

    def start(self, timeout_s: float = 120.0) -> None:
        """Start every host's part and wait until its nodes are up and the graph's links
        are matched."""
        for h in self.dep.hosts:
            self.procs[h.name] = self.net.popen(
                h.name, [str(BIN / "i24-deploy"), str(self.path), "--host", h.name, "--start"],
                self.env(h.name), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for host, proc in self.procs.items():
            _wait_up(host, proc, timeout_s)
        links = [(k.topic, k.subscribers, k.publishers) for k in graph_links(self.dep)]
        probe = next(h.name for h in self.dep.hosts if h.record or h.merger)
        check = subprocess.run(
            self.net.command(probe, [sys.executable, "-c", _CHECK.format(
                links=links, timeout=timeout_s, settle=2.0)]),
            env=self.env(probe), capture_output=True, text=True, timeout=3 * timeout_s)
        if check.returncode != 0:
            raise I24Error(f"the graph's links did not match across the hosts: "
                           f"{check.stderr.strip()[-500:]}")

    def play(self, bag: str | Path, *extra: str, start_in_s: float = 5.0
             ) -> list[subprocess.Popen[str]]:
        """Replay ``bag`` on every camera host (its cameras' topics only), all players
        starting ``start_in_s`` from now (``--start-at``)."""
        at = f"{time.time() + start_in_s:.3f}"
        return [self.net.popen(h.name, [*play_command(self.dep, h.name, str(bag), BIN),
                                        "--wait-for-subscribers", "30", "--start-at", at,
                                        *extra],
                               self.env(h.name), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
                for h in self.dep.hosts if h.cameras]

    def finish(self, players: list[subprocess.Popen[str]], drain_s: float = 2.0) -> int:
        """Wait for the players, let the trackers and the merger release their windows;
        the messages the players published."""
        published = 0
        for p in players:
            out, err = p.communicate(timeout=600)
            found = re.search(r"published (\d+) messages", out)
            if p.returncode != 0 or found is None:
                raise I24Error(f"a player failed ({p.returncode}): {err.strip()[-500:]}")
            published += int(found.group(1))
        time.sleep(drain_s)
        return published

    def cpu_seconds(self, host: str) -> float:
        """CPU seconds used so far by ``host``'s graph processes (players excluded)."""
        pids = subprocess.run(["ip", "netns", "pids", self.net.namespace(host)],
                              capture_output=True, text=True).stdout.split()
        total = 0
        for pid in pids:
            try:
                stat = Path(f"/proc/{pid}/stat").read_text()
                cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            if b"i24-play" in cmdline:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])      # utime, stime
        return total / _TICK

    def stop(self) -> dict[str, tuple[int | None, str]]:
        """SIGINT every host's i24-deploy; each one's exit code and stderr."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        done = {}
        for host, proc in self.procs.items():
            try:
                err = proc.communicate(timeout=60)[1] if proc.returncode is None else ""
            except subprocess.TimeoutExpired:
                proc.kill()
                err = proc.communicate()[1]
            done[host] = (proc.returncode, err)
        return done


def _wait_up(host: str, proc: subprocess.Popen[str], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "nodes up" in line:
            return
        if proc.poll() is not None:
            err = proc.stderr.read() if proc.stderr else ""
            raise I24Error(f"{host}: i24-deploy exited ({proc.returncode}): {err[-800:]}")
    raise I24Error(f"{host}: nodes not up after {timeout_s:.0f} s")

"""Hosts on one machine: Linux network namespaces joined by a bridge of their own.

:class:`NamespaceNetwork` makes one namespace per host and one more holding a bridge; each
host reaches the bridge by a veth pair, with an address of ``10.<a>.<b>.0/24`` inside its
namespace only (its default route points at the bridge, so multicast discovery works and
nothing can leave: the bridge has no other port).  Processes started with
:meth:`NamespaceNetwork.popen` see only their host's interfaces and loopback.
:meth:`link_down` / :meth:`link_up` cut a host off (a network fault).  :meth:`close`
removes every namespace, and with them the veths.  Needs root (``ip netns``).

Namespaces on one machine share ``/dev/shm``: a deployment rehearsed here sets
``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` so that Fast DDS does not pass messages between
"hosts" through shared memory, past the network.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from types import TracebackType
from typing import Any

from i24_msgs_py.errors import I24Error

__all__ = ["NamespaceNetwork", "unavailable_reason"]


def unavailable_reason() -> str | None:
    """Why namespaces cannot be made here (None: they can)."""
    if shutil.which("ip") is None:
        return "no `ip` command (Debian's iproute2)"
    if os.geteuid() != 0:
        return "network namespaces need root"
    probe = f"i24probe{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f"`ip netns add` failed: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


class NamespaceNetwork:
    """Network namespaces as hosts (see the module's docstring).

    Args:
        hosts: host names, in address order (``.1``, ``.2``, ...).
        subnet: the first three octets of the hosts' /24.
        tag: makes the namespace and interface names unique (default: from the pid).
    """

    def __init__(self, hosts: Sequence[str], subnet: str = "10.224.0",
                 tag: str | None = None) -> None:
        if len(set(hosts)) != len(hosts) or not hosts or len(hosts) > 250:
            raise I24Error(f"namespace hosts must be 1-250 distinct names, got {list(hosts)}")
        self.tag = tag or f"{os.getpid() % 100_000}"
        self.hosts = list(hosts)
        self.addresses = {h: f"{subnet}.{k + 1}" for k, h in enumerate(self.hosts)}
        self._bridge_ns = f"i24br{self.tag}"
        self._made: list[str] = []

    def namespace(self, host: str) -> str:
        return f"i24{self.tag}_{self.hosts.index(host)}"

    def interface(self, host: str) -> str:
        """The host's veth inside its namespace (<= 15 characters)."""
        return f"i24v{self.tag}h{self.hosts.index(host)}"

    def _ip(self, *args: str) -> None:
        done = subprocess.run(["ip", *args], capture_output=True, text=True)
        if done.returncode != 0:
            raise I24Error(f"ip {' '.join(args)}: {done.stderr.strip()}")

    def create(self) -> NamespaceNetwork:
        """Make the bridge, the hosts and their links."""
        try:
            self._ip("netns", "add", self._bridge_ns)
            self._made.append(self._bridge_ns)
            br = ["-n", self._bridge_ns]
            self._ip(*br, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0")
            self._ip(*br, "link", "set", "br0", "up")
            for k, host in enumerate(self.hosts):
                ns, dev, peer = self.namespace(host), self.interface(host), f"i24p{self.tag}h{k}"
                self._ip("netns", "add", ns)
                self._made.append(ns)
                self._ip("link", "add", dev, "netns", ns, "type", "veth", "peer", "name", peer,
                         "netns", self._bridge_ns)
                self._ip(*br, "link", "set", peer, "master", "br0")
                self._ip(*br, "link", "set", peer, "up")
                self._ip("-n", ns, "addr", "add", f"{self.addresses[host]}/24", "dev", dev)
                self._ip("-n", ns, "link", "set", "lo", "up")
                self._ip("-n", ns, "link", "set", dev, "up")
                self._ip("-n", ns, "route", "add", "default", "dev", dev)
        except I24Error:
            self.close()
            raise
        return self

    def command(self, host: str, argv: Sequence[str]) -> list[str]:
        """``argv`` run inside ``host``'s namespace."""
        return ["ip", "netns", "exec", self.namespace(host), *argv]

    def popen(self, host: str, argv: Sequence[str], env: Mapping[str, str] | None = None,
              **kwargs: Any) -> subprocess.Popen[Any]:
        """Start ``argv`` on ``host`` (``env``: the whole environment; default: this
        process's)."""
        return subprocess.Popen(self.command(host, argv),
                                env=dict(os.environ if env is None else env), **kwargs)

    def link_down(self, host: str) -> None:
        """Cut ``host`` off the network (its veth down)."""
        self._ip("-n", self.namespace(host), "link", "set", self.interface(host), "down")

    def link_up(self, host: str) -> None:
        """Reconnect ``host`` (its veth up, its default route back)."""
        ns, dev = self.namespace(host), self.interface(host)
        self._ip("-n", ns, "link", "set", dev, "up")
        subprocess.run(["ip", "-n", ns, "route", "replace", "default", "dev", dev],
                       capture_output=True)

    def traffic(self, host: str) -> tuple[int, int]:
        """(bytes received, bytes sent) on ``host``'s veth."""
        base = f"/sys/class/net/{self.interface(host)}/statistics"
        out = subprocess.run(self.command(host, ["cat", f"{base}/rx_bytes", f"{base}/tx_bytes"]),
                             capture_output=True, text=True, check=True).stdout.split()
        return int(out[0]), int(out[1])

    def close(self) -> None:
        """Remove every namespace made (their veths go with them)."""
        while self._made:
            subprocess.run(["ip", "netns", "del", self._made.pop()], capture_output=True)

    def __enter__(self) -> NamespaceNetwork:
        return self.create()

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

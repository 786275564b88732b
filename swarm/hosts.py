"""A team over several "hosts" on one machine: Linux network namespaces on one bridge.

``NetnsHosts(n)`` makes ``n`` namespaces, each with one veth into a bridge in the root
namespace (addresses ``10.88.0.<i>/24`` for host ``i``, ``10.88.0.254`` for the root side), and
tears all of it down on exit, failure included. It needs root (``ip netns``); ``available()``
says whether this machine can make them, and why not.

``plan(n_hosts, n_agents)`` places a team: router ``i`` on host ``i``, each joining the routers
of the hosts before it (a mesh, not a star); agent ``k`` on host ``k mod n + 1`` (the leader on
host 1), the ground bridge on the last host.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass

__all__ = ["HostsError", "NetnsHosts", "Placement", "available", "plan"]

PORT = 7447
SUBNET = "10.88.0"


class HostsError(RuntimeError):
    """The namespaces could not be made (the message names the command and its error)."""


@dataclass(frozen=True)
class Placement:
    """Where each part of a team runs: host numbers from 1."""

    n_hosts: int
    agent_host: tuple[int, ...]
    ground_host: int

    def address(self, host: int) -> str:
        return f"{SUBNET}.{host}"

    def router_endpoint(self, host: int) -> str:
        return f"tcp/{self.address(host)}:{PORT}"

    def router_connects(self, host: int) -> list[str]:
        """The routers that host ``host``'s router joins: every earlier host's."""
        return [self.router_endpoint(h) for h in range(1, host)]


def plan(n_hosts: int, n_agents: int) -> Placement:
    if n_hosts < 2:
        raise HostsError(f"a team over hosts needs at least 2 hosts, got {n_hosts}")
    agents = tuple(k % n_hosts + 1 for k in range(n_agents))
    return Placement(n_hosts, agents, ground_host=n_hosts)


def available() -> str | None:
    """None when this process can make network namespaces, else why not (one line)."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    if shutil.which("ip") is None:
        return "the ip command (iproute2) is missing"
    probe = f"emprobe{os.getpid() % 10000}"
    r = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if r.returncode != 0:
        return f"ip netns add failed: {r.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


class NetnsHosts:
    """``n`` namespaces on one bridge; a context manager that always cleans up."""

    def __init__(self, n_hosts: int, *, tag: str | None = None) -> None:
        self.n = int(n_hosts)
        self.tag = tag or f"em{os.getpid() % 100000}"
        self.bridge = f"{self.tag}br"
        self._made: list[list[str]] = []  # undo commands, newest last

    def namespace(self, host: int) -> str:
        return f"{self.tag}h{host}"

    def _veth(self, host: int) -> tuple[str, str]:
        return f"{self.tag}v{host}", f"{self.tag}p{host}"

    def exec_prefix(self, host: int) -> list[str]:
        """Prefix a command with this to run it on host ``host``."""
        return ["ip", "netns", "exec", self.namespace(host)]

    @staticmethod
    def _ip(*args: str) -> None:
        r = subprocess.run(["ip", *args], capture_output=True, text=True)
        if r.returncode != 0:
            raise HostsError(f"ip {' '.join(args)}: {r.stderr.strip()}")

    def __enter__(self) -> NetnsHosts:
        try:
            self._ip("link", "add", self.bridge, "type", "bridge")
            self._made.append(["link", "del", self.bridge])
            self._ip("addr", "add", f"{SUBNET}.254/24", "dev", self.bridge)
            self._ip("link", "set", self.bridge, "up")
            for h in range(1, self.n + 1):
                ns = self.namespace(h)
                outer, inner = self._veth(h)
                self._ip("netns", "add", ns)
                self._made.append(["netns", "del", ns])
                self._ip("link", "add", outer, "type", "veth", "peer", "name", inner)
                self._made.append(["link", "del", outer])
                self._ip("link", "set", inner, "netns", ns)
                self._ip("link", "set", outer, "master", self.bridge, "up")
                self._ip("-n", ns, "addr", "add", f"{SUBNET}.{h}/24", "dev", inner)
                self._ip("-n", ns, "link", "set", inner, "up")
                self._ip("-n", ns, "link", "set", "lo", "up")
        except BaseException:
            self.close()
            raise
        return self

    def set_link(self, host: int, up: bool) -> None:
        """Cut host ``host`` off the bridge (a partition), or join it again."""
        self._ip("link", "set", self._veth(host)[0], "up" if up else "down")

    def close(self) -> None:
        """Undo everything made, newest first; what is already gone is no error."""
        while self._made:
            subprocess.run(["ip", *self._made.pop()], capture_output=True)

    def __exit__(self, *exc) -> None:
        self.close()

"""Linux network namespaces as separate hosts on one machine, for multi-host tests.

Each host is a namespace with loopback and one veth into a bridge of the root
namespace (multicast flooded: the bridge has no IGMP querier); addresses are private
(10.77.0.0/24) and no route leads anywhere else. Everything is removed on exit, and
any process still running in a namespace then is reported and killed.
"""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager


def run(*argv: str) -> None:
    subprocess.run(argv, check=True, capture_output=True, text=True)


def cannot_create_namespaces() -> str:
    """Why this machine cannot run the test, or '' if it can."""
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add); running as an unprivileged user"
    probe = f"cbprobe{os.getpid() % 10000}"
    try:
        run("ip", "netns", "add", probe)
    except (OSError, subprocess.CalledProcessError) as exc:
        return f"cannot create a network namespace here: {getattr(exc, 'stderr', None) or exc}"
    run("ip", "netns", "del", probe)
    return ""


def leftover_pids(namespaces: list[str]) -> list[str]:
    out = []
    for ns in namespaces:
        out += subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True).stdout.split()
    return out


@contextmanager
def hosts(names: list[str], *, block_multicast: bool = False) -> Iterator[dict[str, tuple[str, str]]]:
    """Create one namespace per name; yield ``{name: (namespace, address)}``.

    ``block_multicast`` forbids multicast group joins in every host, as on networks
    where multicast is filtered (discovery then needs ROS_STATIC_PEERS).
    """
    tag = f"cb{os.getpid() % 10000:04d}"
    bridge = f"{tag}br"
    made: dict[str, tuple[str, str]] = {}
    try:
        run("ip", "link", "add", bridge, "type", "bridge", "mcast_snooping", "0")
        run("ip", "link", "set", bridge, "up")
        for k, name in enumerate(names, start=1):
            ns, veth = f"{tag}{name}", f"{tag}v{name}"
            run("ip", "netns", "add", ns)
            made[name] = (ns, f"10.77.0.{k}")
            run("ip", "link", "add", veth, "type", "veth", "peer", "name", f"{veth}b")
            run("ip", "link", "set", veth, "netns", ns)
            run("ip", "link", "set", f"{veth}b", "master", bridge)
            run("ip", "link", "set", f"{veth}b", "up")
            run("ip", "-n", ns, "link", "set", "lo", "up")
            run("ip", "-n", ns, "addr", "add", f"10.77.0.{k}/24", "dev", veth)
            run("ip", "-n", ns, "link", "set", veth, "up")
            if block_multicast:
                run("ip", "netns", "exec", ns, "sysctl", "-qw", "net.ipv4.igmp_max_memberships=0")
        yield made
    finally:
        for ns, _ in made.values():
            for pid in leftover_pids([ns]):
                subprocess.run(["kill", "-9", pid], capture_output=True)
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        for name in names:  # a veth still in the root namespace if set-up stopped half-way
            subprocess.run(["ip", "link", "del", f"{tag}v{name}b"], capture_output=True)
        subprocess.run(["ip", "link", "del", bridge], capture_output=True)

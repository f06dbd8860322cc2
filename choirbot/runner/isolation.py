"""Keep each run on its own DDS domain, so that two runs on one machine never cross.

The user's ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE`` win, as with every
ROS 2 tool. Otherwise a free domain is claimed with a lock file held for the run, and
discovery is kept on this machine (``LOCALHOST``). The run's processes also get the
same numeric kernels on every machine (:mod:`choirbot.runner.kernels`). A run's
folder keeps its DDS settings (:data:`ROS_ENV_FILE`), and :func:`cli_command` says how
the user joins it from their shell.
"""

from __future__ import annotations

import fcntl
import os
import random
import shlex
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from choirbot.errors import ChoirbotError
from choirbot.ros.qos import use_toolbox_dds_profile
from choirbot.runner.kernels import pin_kernels

#: A results folder's DDS settings, for ``choirbot --run FOLDER ...`` to join its domain.
ROS_ENV_FILE = "ros_env.json"
#: How the user calls the choirbot command, when whatever started this knows better
#: (run.py sets it: ``python3 run.py``).
CLI_VARIABLE = "CHOIRBOT_CLI"


def cli_command() -> str:
    """The ``choirbot`` command as the user can type it where they stand: as
    :data:`CLI_VARIABLE` says; ``choirbot`` when that on their PATH is this
    installation's; else this installation's script by its path (``.venv/bin/choirbot``)."""
    given = os.environ.get(CLI_VARIABLE)
    if given:
        return given
    script = Path(sys.executable).parent / "choirbot"
    found = shutil.which("choirbot")
    if found is not None and Path(found).resolve() == script.resolve():
        return "choirbot"
    if script.exists():
        return min(os.path.relpath(script), str(script.absolute()), key=len)
    return f"{shlex.quote(sys.executable)} -m choirbot.cli"


#: Domains that cannot collide with ephemeral ports on Linux (ROS 2 docs: 0-101).
DOMAINS = range(1, 102)


class DomainClaim:
    """A DDS domain held for the lifetime of this object (see :func:`claim_domain`)."""

    def __init__(self, domain_id: int, lock: IO[str] | None) -> None:
        self.domain_id = domain_id
        self._lock = lock

    def release(self) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None


def claim_domain(env: dict[str, str] | None = None) -> DomainClaim:
    """Use ``ROS_DOMAIN_ID`` from ``env`` if set, else lock a domain nobody here holds."""
    env = os.environ if env is None else env
    if env.get("ROS_DOMAIN_ID"):
        return DomainClaim(int(env["ROS_DOMAIN_ID"]), None)
    _lock_dir().mkdir(exist_ok=True)
    for domain in random.sample(DOMAINS, len(DOMAINS)):
        handle = open(domain_lock(domain), "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return DomainClaim(domain, handle)
    raise ChoirbotError(f"every DDS domain in {DOMAINS.start}..{DOMAINS.stop - 1} is in use on this machine")


def _lock_dir() -> Path:
    return Path(tempfile.gettempdir()) / "choirbot-domains"


def domain_lock(domain_id: int) -> Path:
    """The lock file that claims ``domain_id`` on this machine (:func:`claim_domain`)."""
    return _lock_dir() / f"{domain_id}.lock"


def domain_holders(domain_id: int) -> set[int]:
    """The processes that hold ``domain_id``'s lock (Linux: ``/proc/locks``)."""
    try:
        inode = domain_lock(domain_id).stat().st_ino
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return set()
    holders = set()
    for line in lines:  # "1: FLOCK  ADVISORY  WRITE 4242 00:1f:131 0 EOF"
        fields = line.split()
        if len(fields) > 5 and fields[1] == "FLOCK" and fields[5].rsplit(":", 1)[-1] == str(inode):
            holders.add(int(fields[4]))
    return holders


def isolated_env(domain_id: int, env: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a run's processes: its domain, and by default localhost
    discovery, the toolbox's Fast DDS profile and the pinned numeric kernels."""
    out = dict(os.environ if env is None else env)
    out["ROS_DOMAIN_ID"] = str(domain_id)
    out.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    use_toolbox_dds_profile(out)
    pin_kernels(out)
    return out


@contextmanager
def patched_environ(values: Mapping[str, str]) -> Iterator[None]:
    """``os.environ`` with ``values`` for the block (rclpy and Fast DDS read the domain,
    the discovery range and the profile from it), then as it was, variables that were
    not set unset again."""
    saved = {key: os.environ.get(key) for key in values}
    try:
        os.environ.update(values)
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value

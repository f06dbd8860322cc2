"""Child processes of a run: started in their own process groups, always stopped.

rclpy nodes shut down cleanly on SIGINT; a process still alive after the grace period
gets SIGTERM, then SIGKILL (a process stuck in an executor was seen ignoring SIGTERM).
Children also get SIGTERM from the kernel if the parent dies without cleaning up (Linux).
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import IO

_PR_SET_PDEATHSIG = 1
_prctl = ctypes.CDLL(None, use_errno=True).prctl  # looked up before any fork


def die_with_parent(parent: int) -> None:
    """In the child, before exec: get SIGTERM if the runner (``parent``) dies, even by
    SIGKILL; and end at once if it died before this was asked for (between the fork and
    now the kernel had nobody to tell)."""
    _prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:
        os._exit(1)


@dataclass
class Child:
    name: str
    argv: list[str]
    process: subprocess.Popen
    log_path: Path
    _log: IO[bytes] = field(repr=False)

    @property
    def returncode(self) -> int | None:
        return self.process.poll()

    def ended_how(self) -> str:
        """How it ended, in words: an exit code, or the signal that stopped or killed it
        (a process of the toolbox stopped by SIGINT or SIGTERM exits with 128 plus its
        number: :func:`choirbot.ros.spin.run_nodes`)."""
        code = self.returncode
        if code is not None and code < 0:
            return f"was killed ({signal.Signals(-code).name})"
        if code is not None and code - 128 in (signal.SIGINT, signal.SIGTERM):
            return f"was interrupted ({signal.Signals(code - 128).name})"
        return f"exited with code {code}"

    def log_tail(self, lines: int = 5) -> str:
        text = self.log_path.read_text(errors="replace").strip().splitlines()
        return "\n".join(text[-lines:])


class ProcessGroup:
    """The processes of one run, each logging to ``<log_dir>/<name>.log``."""

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir = log_dir
        self.env = env
        self.children: list[Child] = []
        log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, argv: list[str]) -> Child:
        log_path = self.log_dir / f"{name}.log"
        log = open(log_path, "wb")  # closed in stop()
        try:
            process = subprocess.Popen(
                argv,
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env=self.env,
                start_new_session=True,
                preexec_fn=partial(die_with_parent, os.getpid()),
            )
        except OSError:
            log.close()
            raise
        child = Child(name, argv, process, log_path, log)
        self.children.append(child)
        return child

    def failed(self, must_run: list[Child]) -> list[Child]:
        """Children that ended with a non-zero exit code, and those of ``must_run`` that ended at all."""
        return [c for c in self.children if c.returncode not in (None, 0) or (c in must_run and c.returncode == 0)]

    def stop(self, children: list[Child], grace_sec: float = 5.0) -> None:
        """SIGINT, then SIGTERM, then SIGKILL, each to the whole process group."""
        for sig, wait_sec in ((signal.SIGINT, grace_sec), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            alive = [c for c in children if c.returncode is None]
            if not alive:
                break
            for c in alive:
                try:
                    os.killpg(c.process.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait_sec
            while time.monotonic() < deadline and any(c.returncode is None for c in alive):
                time.sleep(0.05)
        for c in children:
            c.process.wait()
            c._log.close()

    def stop_all(self, grace_sec: float = 5.0) -> None:
        self.stop(self.children, grace_sec)

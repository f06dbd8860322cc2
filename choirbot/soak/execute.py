"""One run of a soak, as a user's command in a process of its own: its results folder
(on a full or read-only disk, if that is its fault), its bound (a run that outlives it
has every thread's stack dumped, then is killed), the runner killed with SIGKILL (if
that is its fault), and what it left behind."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from choirbot.core.auth import key_folders_of
from choirbot.ros.figures import FIGURES_VARIABLE
from choirbot.runner.isolation import domain_holders
from choirbot.soak.draw import FULL_DISK, KILL_RUNNER, READ_ONLY_DISK, STOPPED_LINE, SoakRun
from choirbot.sweep.worker import SET_ASIDE

#: Wall seconds a killed runner's processes have to end (they get SIGTERM from the
#: kernel and have choirbot.ros.spin.STOP_DEADLINE_SEC to go down), and any other run's
#: once its runner has returned (none should be left: it waits for its children).
KILLED_RUNNER_GRACE_S, GRACE_S = 20.0, 2.0
#: Wall seconds the processes of a run that outlived its bound have to dump their stacks.
STACKS_S = 3.0
CONSOLE = "console.log"


@dataclass
class Outcome:
    """What a run did: its exit code (None: it outlived its bound, and was killed),
    wall time, what it printed, its ``metrics.json`` (``metrics_state``: absent,
    complete or half-written), its trajectories' bytes, what it left behind, and its
    runner's team key folders still there."""

    run: SoakRun
    folder: Path
    exit_code: int | None
    wall_s: float
    console: str
    metrics: dict | None
    metrics_state: str
    trajectories: bytes | None
    left: list[str] = field(default_factory=list)
    keys: list[Path] = field(default_factory=list)


def execute(run: SoakRun, root: Path, idle_wall_s: float, bound_s: float) -> Outcome:
    """Run ``run`` under ``root``; ``idle_wall_s``: its scenario's idle run's wall time
    (when a runner to kill is killed); ``bound_s``: the wall time it may take."""
    home = root / run.name
    home.mkdir(parents=True, exist_ok=True)
    with disk(run, home) as folder:
        with open(home / CONSOLE, "w+b") as console:
            # its own DDS domain and key, as any run (not the caller's); every process
            # dumps its stacks on SIGABRT
            env = {k: v for k, v in os.environ.items() if k not in SET_ASIDE} | {"PYTHONFAULTHANDLER": "1"}
            start = time.monotonic()
            runner = subprocess.Popen(run.argv(folder), stdout=console, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, env=env, start_new_session=True)  # fmt: skip
            code = _wait(runner, folder, start + bound_s, _killer(run, start, idle_wall_s, Path(console.name)))
            wall = time.monotonic() - start
            grace = KILLED_RUNNER_GRACE_S + (run.stop_s or 0.0) if run.kills_runner else GRACE_S
            left = leftovers(folder, grace, runner.pid)
            console.seek(0)
            text = console.read().decode(errors="replace")
        metrics, state = read_metrics(folder / "metrics.json")
        trajectories = (folder / "trajectories.csv").read_bytes() if (folder / "trajectories.csv").exists() else None
        outcome = Outcome(run, home, code, wall, text, metrics, state, trajectories, left, key_folders_of(runner.pid))
        if folder != home / "run" and folder.exists():  # the disk goes: keep what it held for the report's reader
            shutil.copytree(folder, home / "run", dirs_exist_ok=True, ignore_dangling_symlinks=True)
    return outcome


def _killer(run: SoakRun, start: float, idle_wall_s: float, console: Path) -> Callable[[], bool] | None:
    """When the runner is to be killed (None: never): ``kill_after`` of its idle run's
    wall time in, or of its agent's stop once the runner has said it stopped it."""
    if run.fault == KILL_RUNNER:
        return lambda: time.monotonic() >= start + run.kill_after * idle_wall_s
    if not run.kills_runner:
        return None
    stopped_at: list[float] = []

    def due() -> bool:
        if not stopped_at and STOPPED_LINE in console.read_text(errors="replace"):
            stopped_at.append(time.monotonic())
        return bool(stopped_at) and time.monotonic() >= stopped_at[0] + run.kill_after * run.stop_s

    return due


def _wait(runner: subprocess.Popen, folder: Path, deadline: float, kill: Callable[[], bool] | None) -> int | None:
    """The runner's exit code; SIGKILL once ``kill()`` says so; past ``deadline``, every
    process of the run dumps its stacks (faulthandler, on SIGABRT) and is killed: None."""
    while runner.poll() is None:
        now = time.monotonic()
        if kill is not None and kill():
            runner.kill()
            kill = None
        if now > deadline:
            processes = [runner.pid, *run_processes(folder)]
            for pid in processes:
                _signal(pid, signal.SIGABRT)
            time.sleep(STACKS_S)
            for pid in processes:
                _signal(pid, signal.SIGKILL)
            runner.wait()
            return None
        time.sleep(0.05)
    return runner.returncode


def _signal(pid: int, sig: signal.Signals) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def run_processes(folder: Path) -> list[int]:
    """The processes a run started (the runner hands each its figures' folder, under
    the run's results folder: :data:`~choirbot.ros.figures.FIGURES_VARIABLE`)."""
    mark = f"{FIGURES_VARIABLE}={folder}/".encode()
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            environ = (proc / "environ").read_bytes()
        except OSError:  # gone, or not ours to read
            continue
        if mark in environ:
            found.append(int(proc.name))
    return found


def leftovers(folder: Path, grace_s: float, runner: int) -> list[str]:
    """What the run left behind once ``grace_s`` has passed: its processes, its DDS
    domain's lock held by one of them or by its ``runner`` (another run may hold it
    by now, rightly)."""
    deadline = time.monotonic() + grace_s
    while run_processes(folder) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = []
    for pid in run_processes(folder):
        try:
            cmdline = (Path("/proc") / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        left.append(f"process {pid}: {cmdline[:160]}")
    domain = _domain(folder)
    if domain is not None and domain_holders(domain) & {runner, *run_processes(folder)}:
        left.append(f"DDS domain {domain}'s lock still held by the run")
    return left


def _domain(folder: Path) -> int | None:
    try:
        return int(json.loads((folder / "ros_env.json").read_text())["ROS_DOMAIN_ID"])
    except (OSError, ValueError, KeyError):
        return None


def read_metrics(path: Path) -> tuple[dict | None, str]:
    """``metrics.json``, and whether it is absent, complete, or half-written."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None, "absent"
    try:
        return json.loads(text), "complete"
    except ValueError:
        return None, "half-written"


@contextmanager
def disk(run: SoakRun, home: Path) -> Iterator[Path]:
    """The run's results folder: ``home/run``, or for a disk fault, a folder on a disk of
    its own (tmpfs: ``disk_bytes`` big, or read-only), unmounted afterwards."""
    if run.fault not in (FULL_DISK, READ_ONLY_DISK):
        yield home / "run"
        return
    mount = home / "disk"
    mount.mkdir(exist_ok=True)
    options = "ro,size=64k" if run.fault == READ_ONLY_DISK else f"size={run.disk_bytes}"
    subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(mount)], check=True, capture_output=True)
    try:
        yield mount / "run"
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)


def can_mount() -> str:
    """Why this machine cannot give a run a disk of its own ('' if it can): it takes root."""
    probe = Path(tempfile.mkdtemp(prefix="choirbot-soak-probe-"))
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4k", "tmpfs", str(probe)], capture_output=True)
        if done.returncode != 0:
            return f"cannot mount a tmpfs here ({done.stderr.decode().strip() or 'mount failed'})"
        subprocess.run(["umount", str(probe)], capture_output=True)
        return ""
    except OSError as exc:
        return f"cannot mount a tmpfs here ({exc})"
    finally:
        probe.rmdir()

"""``choirbot.runner.run``: run a scenario end to end from Python, in place of ``ros2 launch``.

    from choirbot.runner import run

    result = run("choirbot_examples/scenarios/hexagon.yaml", layout="per-agent", duration=20)
    result.converged, result.metrics["final_max_edge_error_m"], result.folder

The options are the command line's (``docs/running.md``), as keyword arguments. Bad
input raises the toolbox's named errors before anything starts; a run that fails
returns a result that says why. A run prints nothing (its events go to ``logging`` and
to ``on_event``), never exits the process, installs signal handlers only when asked
(``handle_signals``, as the command line does), and leaves the process environment as
it found it: one run after another in a notebook, a test or a sweep's worker each get
a DDS domain of their own and a results folder of their own.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from choirbot.core.auth import KEY_FILE_VARIABLE, KeyFileError, new_key_file, read_key_file, remove_key_file
from choirbot.core.scenario import Scenario
from choirbot.errors import ChoirbotError
from choirbot.runner.events import Events, RunEvent
from choirbot.runner.isolation import ROS_ENV_FILE, claim_domain, cli_command, isolated_env, patched_environ
from choirbot.runner.monitor import Interrupted, RunError
from choirbot.runner.options import OptionError, RunOptions
from choirbot.runner.plan import Plan, make_plan
from choirbot.runner.report import CpuClock
from choirbot.runner.results import (
    FIGURES,
    METRICS_FILE,
    PART_FILES,
    TRAJECTORIES_FILE,
    ResultsError,
    write_atomically,
    write_metrics,
    writing,
)

#: Signals that end a run the orderly way, with ``handle_signals`` (the terminal going
#: away included).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: A run's previous results in a reused folder, replaced by the new run's.
OLD_RESULTS = (METRICS_FILE, TRAJECTORIES_FILE, "*.png", "animation.*", PART_FILES)
#: One run at a time in a process: a run sets the process's DDS environment.
_RUNNING = threading.Lock()


@dataclass(frozen=True, eq=False)
class RunResult:
    """What a run did: ``metrics`` as written to ``metrics.json`` in ``folder``;
    ``converged`` by the law's metric (False for a law that names none); ``succeeded``
    as the command line's exit code 0 says (converged, or for a law without a metric,
    ran its whole duration); ``end_reason`` in words; ``plan``: what was run (the
    scenario with the options applied, its law)."""

    metrics: dict[str, Any]
    folder: Path
    succeeded: bool
    plan: Plan

    @property
    def converged(self) -> bool:
        return bool(self.metrics.get("converged", False))

    @property
    def end_reason(self) -> str:
        return str(self.metrics.get("end_reason", ""))

    @property
    def complete(self) -> bool:
        """Whether the run went to its end (not stopped by a failure or a signal)."""
        return bool(self.metrics.get("complete", False))


def run(
    scenario: str | Path | Scenario,
    *,
    out: str | Path | None = None,
    name: str | None = None,
    on_event: Callable[[RunEvent], None] | None = None,
    handle_signals: bool = False,
    progress_period_s: float = 1.0,
    exit_when_stuck: bool = False,
    **options: Any,
) -> RunResult:
    """Run ``scenario`` (a scenario file, or a :class:`~choirbot.core.scenario.Scenario`,
    which is not changed) with the runner's ``options`` (:class:`RunOptions`).

    :param out: the results folder (a previous run's results there are replaced);
        default ``results/<name>-<date>-<time>``, a new folder.
    :param name: the run's name, in its default folder and its header (the scenario's).
    :param on_event: called with every :class:`~choirbot.runner.events.RunEvent`.
    :param handle_signals: SIGINT, SIGTERM and SIGHUP end the run the orderly way (the
        handlers found are put back afterwards; the main thread only). Without it, a
        KeyboardInterrupt during the run ends it the same way.
    :param progress_period_s: wall seconds between progress events.
    :param exit_when_stuck: end the process (exit code 1) if the runner's own DDS
        teardown is stuck in a call that holds the GIL, as rclpy's calls into a
        deadlocked Fast DDS do (:meth:`~choirbot.runner.monitor.MonitorLink.close`);
        without it such a stall is only dumped to ``logs/runner-stacks.txt``. The
        command line does.
    :raises ChoirbotError: for a scenario, law or option that does not fit, before
        anything starts (:class:`~choirbot.errors.ScenarioError`, :class:`OptionError`).
    """
    plan = make_plan(scenario, RunOptions.of(options))
    return run_plan(plan, out=out, name=name, on_event=on_event, handle_signals=handle_signals,
                    progress_period_s=progress_period_s, exit_when_stuck=exit_when_stuck)  # fmt: skip


def run_plan(plan: Plan, *, out: str | Path | None = None, name: str | None = None,
             on_event: Callable[[RunEvent], None] | None = None, handle_signals: bool = False,
             progress_period_s: float = 1.0, exit_when_stuck: bool = False) -> RunResult:  # fmt: skip
    """:func:`run` of a plan already made (:func:`~choirbot.runner.plan.make_plan`)."""
    name = plan.scenario.name if name is None else name
    if handle_signals and threading.current_thread() is not threading.main_thread():
        raise OptionError("handle_signals needs the main thread: Python runs signal handlers there")
    if not _RUNNING.acquire(blocking=False):
        raise RunError("a run is already going in this process: one run at a time (it sets the DDS environment)")
    try:
        events = Events(on_event, progress_period_s)
        for line in plan.notes:
            events.note(line)
        for line in plan.warnings:
            events.warning(line)
        given = users_key_file() if plan.auth else None  # before anything: a key file that cannot be used
        folder = prepare_folder(out, name)
        cpu = CpuClock()
        domain = claim_domain()
        # the run's own key, for the agents it starts (agents started elsewhere need the user's)
        made = new_key_file() if plan.auth and given is None and not plan.external_agents else None
        try:
            env = isolated_env(domain.domain_id)
            env.pop(KEY_FILE_VARIABLE, None)
            if given or made:
                env[KEY_FILE_VARIABLE] = str(given or made)
            with patched_environ(env), stop_requests(handle_signals) as stop:
                _announce(plan, name, folder, env, events)
                return _run(plan, folder, domain.domain_id, env, events, stop, cpu, exit_when_stuck)
        finally:
            domain.release()
            if made is not None:
                remove_key_file(made)
    finally:
        _RUNNING.release()


def _announce(plan: Plan, name: str, folder: Path, env: dict[str, str], events: Events) -> None:
    """The run's header and where its DDS traffic is (written for ``choirbot --run FOLDER ...``)."""
    dds = {k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS") if k in env}
    write_atomically(folder / ROS_ENV_FILE, json.dumps(dds) + "\n")
    sc = plan.scenario
    law = sc.guidance.cls.rsplit("/", 1)[-1]
    events.emit("started", f"{name} run: {sc.name} ({law}), N = {sc.n} {sc.robot}, layout {plan.layout}; "
                f"results in {folder}", scenario=sc.name, law=law, n=sc.n, robot=sc.robot, layout=plan.layout,
                folder=folder)  # fmt: skip
    events.note(f"DDS: ROS_DOMAIN_ID={dds['ROS_DOMAIN_ID']}, discovery {dds['ROS_AUTOMATIC_DISCOVERY_RANGE']}; "
                f"look inside with: {cli_command()} --run {shlex.quote(str(folder))} topic list")  # fmt: skip


def _run(plan: Plan, folder: Path, domain_id: int, env: dict[str, str], events: Events, stop: list[str],
         cpu: CpuClock, exit_when_stuck: bool) -> RunResult:  # fmt: skip
    from choirbot.runner.session import Session

    sc = plan.scenario
    extra: dict = {"complete": False, "scenario": sc.name, "law": sc.guidance.cls, "robot": sc.robot,
                   "layout": plan.layout, **plan.facts, "ros_domain_id": domain_id}  # fmt: skip
    wall_start, achieved, session = time.monotonic(), False, None
    try:
        session = Session(plan, folder, domain_id, env, events, stop, cpu)
        startup = session.start()
        extra.update(startup_wall_time_s=round(startup, 3), discovery_wall_time_s=round(session.discovery_s, 3),
                     processes=session.supervisor.process_count)  # fmt: skip
        events.note(f"all {sc.n} agents up after {startup:.1f} s; running")
        achieved, why = session.step()
        session.land()
        extra.update(complete=True, end_reason=why)
        events.emit("ended", why, outcome="done")
    except (Interrupted, KeyboardInterrupt) as exc:
        extra["end_reason"] = f"interrupted ({exc if isinstance(exc, Interrupted) else 'SIGINT'})"
        events.emit("ended", extra["end_reason"], outcome="interrupted")
    except ChoirbotError as exc:  # a process died, start-up timed out, ...: the run failed, the input was fine
        extra["end_reason"] = str(exc)
        events.emit("ended", str(exc), outcome="failed")
    finally:
        if session is not None and not session.close(achieved, extra.get("end_reason", ""), exit_when_stuck):
            extra["runner_teardown_stuck"] = True  # for the command line, which then exits at once
        extra["wall_time_s"] = round(time.monotonic() - wall_start, 3)
        try:
            metrics = session.report(extra) if session is not None else _report_nothing(folder, extra, events)
        finally:
            if session is not None:
                session.release()
    laws_failed = bool(metrics.get("law_never_usable") or metrics.get("law_raised"))
    judged = (plan.convergence is None or bool(metrics.get("converged"))) and not laws_failed
    return RunResult(metrics, folder, achieved and judged and "results_error" not in metrics, plan)


def _report_nothing(folder: Path, extra: dict, events: Events) -> dict:
    """The metrics of a run that never got going (its session not even made)."""
    metrics = {"samples": 0, **extra}
    try:
        write_metrics(folder, metrics)
    except ResultsError as exc:
        metrics["results_error"] = str(exc)
        events.warning(f"error: {exc}")
    return metrics


def users_key_file() -> Path | None:
    """The team's key file :data:`~choirbot.core.auth.KEY_FILE_VARIABLE` names, checked
    (agents on other machines share it; docs/faults.md#authenticated-team-messages);
    None if it names none (a run then makes a key of its own, never written into its
    results, removed after it).

    :raises OptionError: for a key file that cannot be used.
    """
    given = os.environ.get(KEY_FILE_VARIABLE)
    if not given:
        return None
    try:
        read_key_file(given)
    except KeyFileError as exc:
        raise OptionError(f"{KEY_FILE_VARIABLE}: {exc}") from None
    return Path(given)


@contextmanager
def stop_requests(handle_signals: bool) -> Iterator[list[str]]:
    """A list that gets the name of every stop signal while the block runs, with
    ``handle_signals``; the handlers found are put back after it. A flag, not an
    exception: raised from a handler, it could land inside rclpy's C++ code and come out
    as another error."""
    stop: list[str] = []
    if not handle_signals:
        yield stop
        return
    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    for s in STOP_SIGNALS:
        signal.signal(s, lambda signum, _frame: stop.append(signal.Signals(signum).name))
    try:
        yield stop
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)


def prepare_folder(out: str | Path | None, name: str) -> Path:
    """``out``, made if missing, with a previous run's results removed; or a new folder
    ``results/<name>-<date>-<time>`` (with ``-2``, ``-3`` ... if runs start in the same second)."""
    if out is None:
        return fresh_results_folder(name)
    folder = Path(out)
    with writing(folder):
        folder.mkdir(parents=True, exist_ok=True)
        for pattern in OLD_RESULTS:  # a reused folder must not mix this run's results with an older one's
            for old in folder.glob(pattern):
                old.unlink()
        shutil.rmtree(folder / FIGURES, ignore_errors=True)  # what the older run's processes handed over
        probe = folder / f".{os.getpid()}.probe"  # a read-only disk says so now, not at the run's end
        probe.write_bytes(b"")
        probe.unlink()
    return folder


def fresh_results_folder(prefix: str, parent: Path = Path("results")) -> Path:
    """A folder made for this run only, ``parent/<prefix>-<date>-<time>[-k]``."""
    stem = datetime.now().strftime(f"{prefix}-%Y%m%d-%H%M%S")
    with writing(parent):
        parent.mkdir(parents=True, exist_ok=True)
        for k in range(1, 1000):
            folder = parent / (stem if k == 1 else f"{stem}-{k}")
            try:
                folder.mkdir()
            except FileExistsError:
                continue
            return folder
    raise RunError(f"{parent}: a thousand runs named {stem} already")

"""The run's loop once the team is up: take the monitor's samples as sim time goes on,
show them, inject the planned fault, and end the run at the sample that decides it.

The run ends at that sample, whatever came in after it: in lockstep, the same scenario
ends at the same sim time with the same positions.
"""

from __future__ import annotations

import bisect
import time
from collections.abc import Callable
from dataclasses import dataclass

from choirbot.core.metrics import ConvergenceWatch
from choirbot.core.proximity import min_pairwise_distance
from choirbot.core.recording import positions_of
from choirbot.core.scenario import Scenario
from choirbot.core.task_metrics import served_tasks
from choirbot.guidance.distributed_control import LAW_FAILING_S
from choirbot.guidance.figures import LAW_FAILING, TASKS
from choirbot.runner.events import Events
from choirbot.runner.faults import FaultInjector
from choirbot.runner.monitor import MonitorLink, RunError
from choirbot.runner.plan import Plan
from choirbot.runner.watchers import Views

STALL_SEC = 15.0  # wall seconds without a new sample before the run is declared stuck


@dataclass
class Stepped:
    """How far the run got: the monitor's sample that ended it, and the sim time and
    wall time from the unpause to that sample."""

    end_sample: int | None = None
    sim_s: float = 0.0
    wall_s: float = 0.0


def step(plan: Plan, link: MonitorLink, views: Views, fault: FaultInjector | None, events: Events,
         stepped: Stepped, unpaused_at: float, figures: Callable[[], dict]) -> tuple[bool, str]:  # fmt: skip
    """Spin until the run is decided; return whether it achieved what it had to (converged
    by the law's metric, served the scenario's ``tasks.serve`` tasks, or, for a law that
    names neither, ran its whole duration) and why it ended: at the latest, its duration;
    sooner, when every agent's law has given nothing usable from the start
    (:data:`~choirbot.guidance.distributed_control.LAW_FAILING_S`: every robot holds, so
    nothing changes). ``stepped`` is kept up to date as samples come in; ``figures()``:
    what the processes have handed over so far.

    :raises RunError: when sim time stalls.
    """
    scenario, convergence = plan.scenario, plan.convergence
    duration = scenario.duration_s
    watch = ConvergenceWatch(scenario.tolerance_m, scenario.hold_s) if convergence is not None else None
    recording = link.monitor.recording
    next_progress = last_sample = time.monotonic()
    while True:
        link.spin_once()
        new, link.monitor.new_samples = link.monitor.new_samples, 0
        if new:
            last_sample = time.monotonic()
        elif last_sample + STALL_SEC < time.monotonic():
            raise RunError(f"sim time has not advanced for {STALL_SEC:g} s of wall time (simulator paused or stuck?)")
        if not recording.times:
            continue
        due = decided_early(scenario, figures())
        for k in range(len(recording.times) - new, len(recording.times)):
            t = recording.times[k]  # t = 0 at unpause
            if due is not None and t >= due[0] - 1e-9:
                break
            stepped.end_sample, stepped.sim_s, stepped.wall_s = k, t, time.monotonic() - unpaused_at
            views.show(t, recording.states[k])
            if watch is not None and not (fault is not None and fault.pending):
                positions = positions_of(recording.states[k], scenario.model.dims)
                if watch.update(t, convergence.value(positions, scenario, t)):
                    return True, (f"converged: {convergence.name} under {scenario.tolerance_m:g} m "
                                  f"for {scenario.hold_s:g} s")  # fmt: skip
            if t >= duration:
                if plan.scenario.tasks is not None:
                    return False, (f"served {len(_served(figures()))} of {plan.scenario.tasks.serve} tasks within "
                                   f"{plan.duration_from} {duration:g} s of sim time")  # fmt: skip
                if convergence is None:
                    return True, f"ran the whole {plan.duration_from} {duration:g} s of sim time"
                return False, f"not converged within {plan.duration_from} {duration:g} s of sim time"
        if due is not None and recording.times[-1] >= due[0] - 1e-9:  # at the first sample from then
            k = bisect.bisect_left(recording.times, due[0] - 1e-9)
            stepped.end_sample, stepped.sim_s, stepped.wall_s = k, recording.times[k], time.monotonic() - unpaused_at
            return due[1], due[2]
        if fault is not None:
            fault.inject_when_due()
        if time.monotonic() >= next_progress:
            next_progress += events.progress_period_s
            _progress(plan, recording.times[-1], positions_of(recording.states[-1], plan.scenario.model.dims), stepped,
                      events)  # fmt: skip


def decided_early(scenario: Scenario, figures: dict) -> tuple[float, bool, str] | None:
    """The sim time a run is decided at before its duration, from what its processes
    handed over: its last task to serve served (achieved), or every agent's law failing
    from the start (not); whether it achieved what it had to, and why; None while neither."""
    if scenario.tasks is not None:
        served = _served(figures)
        if len(served) >= scenario.tasks.serve:
            return served[scenario.tasks.serve - 1], True, f"served {scenario.tasks.serve} tasks"
    failing = figures.get(LAW_FAILING, {})
    if failing and set(failing) >= set(scenario.namespaces):
        why = (f"no agent's law gave a usable input in its first {LAW_FAILING_S:g} s of sim time (each raised, "
               "or gave nothing usable): every robot holds, and nothing would change")  # fmt: skip
        return max(r["t"] for r in failing.values()), False, why
    return None


def _served(figures: dict) -> list[float]:
    """The sim times tasks were served at so far, in order."""
    return [t for t, _, _ in served_tasks(figures.get(TASKS, {}))]


def _progress(plan: Plan, t: float, positions, stepped: Stepped, events: Events) -> None:
    c = plan.convergence
    metric = "" if c is None else f"{c.name} {c.value(positions, plan.scenario, t):7.4f} m   "
    min_distance, rtf = min_pairwise_distance(positions), t / max(stepped.wall_s, 1e-9)
    status = f"t = {t:6.1f} s   {metric}min distance {min_distance:5.2f} m   real-time factor {rtf:4.2f}"
    events.emit("progress", status, t=t, duration=plan.scenario.duration_s, metric=metric,
                min_distance=min_distance, rtf=rtf)  # fmt: skip

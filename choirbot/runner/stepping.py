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

from choirbot.core.metrics import ConvergenceWatch, min_pairwise_distance
from choirbot.core.recording import positions_of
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
         stepped: Stepped, unpaused_at: float, served: Callable[[], list[float]]) -> tuple[bool, str]:  # fmt: skip
    """Spin until the run is decided; return whether it achieved what it had to (converged
    by the law's metric, served the scenario's ``tasks.serve`` tasks, or, for a law that
    names neither, ran its whole duration) and why it ended. ``stepped`` is kept up to
    date as samples come in; ``served()``: the sim times tasks were served at so far, in order.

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
        if plan.scenario.tasks is not None:  # the run ends at the first sample from the last task's serving
            due = served()[plan.scenario.tasks.serve - 1 :][:1]
            if due and recording.times[-1] >= due[0]:
                k = bisect.bisect_left(recording.times, due[0] - 1e-9)
                stepped.end_sample, stepped.sim_s = k, recording.times[k]
                stepped.wall_s = time.monotonic() - unpaused_at
                return True, f"served {plan.scenario.tasks.serve} tasks"
        for k in range(len(recording.times) - new, len(recording.times)):
            t = recording.times[k]  # t = 0 at unpause
            stepped.end_sample, stepped.sim_s, stepped.wall_s = k, t, time.monotonic() - unpaused_at
            views.show(t, recording.states[k])
            if watch is not None and not (fault is not None and fault.pending):
                positions = positions_of(recording.states[k], scenario.model.dims)
                if watch.update(t, convergence.value(positions, scenario, t)):
                    return True, (f"converged: {convergence.name} under {scenario.tolerance_m:g} m "
                                  f"for {scenario.hold_s:g} s")  # fmt: skip
            if t >= duration:
                if plan.scenario.tasks is not None:
                    return False, (f"served {len(served())} of {plan.scenario.tasks.serve} tasks within "
                                   f"{plan.duration_from} {duration:g} s of sim time")  # fmt: skip
                if convergence is None:
                    return True, f"ran the whole {plan.duration_from} {duration:g} s of sim time"
                return False, f"not converged within {plan.duration_from} {duration:g} s of sim time"
        if fault is not None:
            fault.inject_when_due()
        if time.monotonic() >= next_progress:
            next_progress += events.progress_period_s
            _progress(plan, recording.times[-1], positions_of(recording.states[-1], plan.scenario.model.dims), stepped,
                      events)  # fmt: skip


def _progress(plan: Plan, t: float, positions, stepped: Stepped, events: Events) -> None:
    c = plan.convergence
    metric = "" if c is None else f"{c.name} {c.value(positions, plan.scenario, t):7.4f} m   "
    min_distance, rtf = min_pairwise_distance(positions), t / max(stepped.wall_s, 1e-9)
    status = f"t = {t:6.1f} s   {metric}min distance {min_distance:5.2f} m   real-time factor {rtf:4.2f}"
    events.emit("progress", status, t=t, duration=plan.scenario.duration_s, metric=metric,
                min_distance=min_distance, rtf=rtf)  # fmt: skip

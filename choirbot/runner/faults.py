"""Fault injection (``kill_agent`` at ``at``) and its report: who held, who kept going,
whether the orphan robot stopped (docs/faults.md)."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable

from choirbot.core.metrics import at_rest_since, held_since
from choirbot.core.recording import positions_of
from choirbot.ros.figures import DESTROYED
from choirbot.ros.spin import KILL_NODES_SIGNAL
from choirbot.runner.events import Events
from choirbot.runner.monitor import MonitorLink
from choirbot.runner.plan import Fault, Plan
from choirbot.runner.supervisor import Supervisor

FAULT_TIMEOUT_SEC = 10.0  # wall seconds for an injected fault to take effect


class FaultInjector:
    """Kills the plan's agent once sim time reaches the fault's time: SIGKILL to its
    processes, or, sharing the team's process (``single``), a signal to that process to
    destroy its nodes. Either way its topics go silent.

    Outside a rehearsal the simulator pauses at that time (``pause_at_sec``) and this
    waits until the team state of that step is in: the fault lands on that step however
    far behind the runner runs. Then physics goes on.
    """

    def __init__(self, plan: Plan, link: MonitorLink, supervisor: Supervisor, events: Events,
                 figures: Callable[[], dict]) -> None:  # fmt: skip
        """``figures``: what the run's processes have handed over so far."""
        if plan.fault is None:
            raise ValueError("a fault injector needs a plan with a fault")
        self.plan, self.link, self.supervisor, self.events = plan, link, supervisor, events
        self.figures = figures
        self.fault: Fault = plan.fault
        self.killed_at: float | None = None  # sim time of the injection

    @property
    def pending(self) -> bool:
        return self.killed_at is None

    def inject_when_due(self) -> None:
        t = min(self.link.monitor.latest_stamp_ns) * 1e-9
        if self.killed_at is not None or t < self.fault.at_s - 1e-9:
            return
        ns = self.plan.scenario.namespaces[self.fault.agent]
        victims = self.supervisor.agents.get(self.fault.agent)
        gone: Callable[[], bool]
        if victims is None:  # single: its nodes live in the team's process
            os.kill(self.supervisor.sim.process.pid, KILL_NODES_SIGNAL)
            how = f"destroyed {ns}'s nodes in the {self.supervisor.sim.name} process ({KILL_NODES_SIGNAL.name})"
            # the process says so once they are destroyed: the graph would say it only as discovery allows
            gone = lambda: ns in self.figures().get(DESTROYED, {})  # noqa: E731
        else:
            self.supervisor.victims += victims
            for victim in victims:
                if victim.returncode is None:  # it may have crashed already (keep_going)
                    os.killpg(victim.process.pid, signal.SIGKILL)
            how = f"killed {', '.join(v.name for v in victims)} (SIGKILL)"
            gone = lambda: all(v.returncode is not None for v in victims)  # noqa: E731
        deadline = time.monotonic() + FAULT_TIMEOUT_SEC
        bound = f"the fault took longer than {FAULT_TIMEOUT_SEC:g} s"
        self.link.spin_until(gone, deadline, f"{ns} to be gone", bound)
        self.killed_at = t
        self.link.call("/unpause_physics", deadline, bound)
        self.events.note(f"fault injected: {how} at t = {t:.2f} s")

    def report(self) -> dict:
        """Who held after the injected fault, who kept going, and whether the orphan
        robot stopped. A robot driven by accelerations brakes when it holds: its
        neighbours' final speeds are reported instead of when their inputs went to zero."""
        scenario, monitor, victim = self.plan.scenario, self.link.monitor, self.fault.agent
        recording = monitor.recording
        report: dict = {"killed": scenario.namespaces[victim], "at_s": round(self.killed_at - recording.times[0], 3)}
        report["neighbors"], report["others"] = {}, {}
        final = recording.states[-1]
        for i, ns in enumerate(scenario.namespaces):
            if i == victim:
                continue
            log = monitor.inputs[i]
            if victim in scenario.neighbors(i)[0] and scenario.input == "acceleration":
                report["neighbors"][ns] = {"final_speed_mps": float(abs(final[i, 3]))}
            elif victim in scenario.neighbors(i)[0]:  # i hears the victim: it must hold
                since = held_since(log, self.killed_at)
                report["neighbors"][ns] = {
                    "held": since is not None,
                    "held_after_s": None if since is None else round(since - self.killed_at, 3),
                }
            else:
                report["others"][ns] = {"kept_going": any(u > 0 for t, u in log if t > self.killed_at)}
        report["killed_robot_final_speed_mps"] = float(abs(final[victim, 3]))
        times, states = recording.arrays()
        rest = at_rest_since(times, positions_of(states, scenario.model.dims)[:, victim], self.killed_at)
        report["killed_robot_at_rest_after_s"] = None if rest is None else round(rest - self.killed_at, 3)
        return report

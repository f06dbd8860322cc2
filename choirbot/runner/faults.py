"""Fault injection at a sim time (``at``), and its report (docs/faults.md):

- ``kill_agent``: the agent's processes killed (or, sharing the team's process in
  ``single``, its nodes destroyed); who held, who kept going, whether its robot stopped;
- ``stop_agent`` for ``stop_for`` wall seconds: the processes hosting the agent's nodes
  stopped (SIGSTOP) and resumed (SIGCONT), as a machine that stalls; the same report;
- ``kill_simulator``: the robots' process killed; the run cannot go on, and says so.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable

from choirbot.core.metrics import at_rest_since, held_since
from choirbot.core.recording import positions_of
from choirbot.ros.figures import DESTROYED
from choirbot.ros.spin import KILL_NODES_SIGNAL
from choirbot.runner.events import Events
from choirbot.runner.monitor import MonitorLink, RunError
from choirbot.runner.plan import KILL_AGENT, KILL_SIMULATOR, STOP_AGENT, Fault, Plan
from choirbot.runner.processes import Child
from choirbot.runner.supervisor import Supervisor

FAULT_TIMEOUT_SEC = 10.0  # wall seconds for an injected fault to take effect
#: What resumes a stop's processes in its time, from a process of its own: a runner
#: killed meanwhile (SIGKILL, a Dask worker interrupted) resumes nothing, and a stopped
#: process acts on no signal but SIGKILL and SIGCONT (not the SIGTERM its runner's death
#: sends it): it would stay stopped for good.
RESUMER = """
import os, signal, sys, time
time.sleep(float(sys.argv[1]))
for group in sys.argv[2:]:
    try:
        os.killpg(int(group), signal.SIGCONT)
    except ProcessLookupError:
        pass
"""


class FaultInjector:
    """Injects the plan's fault once sim time reaches its time. Outside a rehearsal the
    simulator pauses at that time (``pause_at_sec``) and this waits until the team
    state of that step is in: the fault lands on that step however far behind the
    runner runs. Then physics goes on.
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
        self._stopped: list[Child] = []  # stop_agent: the processes stopped, until resumed
        self._resume_at = 0.0  # ... and when (monotonic)
        self._resumer: subprocess.Popen | None = None  # ... and what resumes them if this cannot
        self.resumed_at: float | None = None  # ... and the sim time it was when they were

    @property
    def pending(self) -> bool:
        return self.killed_at is None

    def inject_when_due(self) -> None:
        """Inject the fault once due; resume what it stopped once its time is up."""
        if self._stopped and time.monotonic() >= self._resume_at:
            self.resume()
        t = min(self.link.monitor.latest_stamp_ns) * 1e-9
        if self.killed_at is not None or t < self.fault.at_s - 1e-9:
            return
        deadline = time.monotonic() + FAULT_TIMEOUT_SEC
        bound = f"the fault took longer than {FAULT_TIMEOUT_SEC:g} s"
        {KILL_AGENT: self._kill_agent, STOP_AGENT: self._stop_agent, KILL_SIMULATOR: self._kill_simulator}[
            self.fault.kind
        ](t, deadline, bound)

    def _kill_agent(self, t: float, deadline: float, bound: str) -> None:
        ns = self.plan.scenario.namespaces[self.fault.agent]
        victims = self.supervisor.agents.get(self.fault.agent)
        gone: Callable[[], bool]
        if victims is None:  # single, groups: its nodes live in a process with others'
            host = self.supervisor.host(self.fault.agent)
            os.kill(host.process.pid, KILL_NODES_SIGNAL)
            how = f"destroyed {ns}'s nodes in the {host.name} process ({KILL_NODES_SIGNAL.name})"
            # the process says so once they are destroyed: the graph would say it only as discovery allows
            gone = lambda: ns in self.figures().get(DESTROYED, {})  # noqa: E731
        else:
            self.supervisor.victims += victims
            for victim in victims:
                if victim.returncode is None:  # it may have crashed already (keep_going)
                    os.killpg(victim.process.pid, signal.SIGKILL)
            how = f"killed {', '.join(v.name for v in victims)} (SIGKILL)"
            gone = lambda: all(v.returncode is not None for v in victims)  # noqa: E731
        self.link.spin_until(gone, deadline, f"{ns} to be gone", bound)
        self.killed_at = t
        self.link.call("/unpause_physics", deadline, bound)
        self.events.note(f"fault injected: {how} at t = {t:.2f} s")

    def _stop_agent(self, t: float, deadline: float, bound: str) -> None:
        """Physics goes on first, then the agent's processes stop (in ``single`` the
        team's, the simulator's too): a stalled machine, not a paused run."""
        hosts = self.supervisor.agents.get(self.fault.agent) or [self.supervisor.host(self.fault.agent)]
        self.link.call("/unpause_physics", deadline, bound)
        groups = [str(h.process.pid) for h in hosts]
        self._resumer = subprocess.Popen([sys.executable, "-c", RESUMER, f"{self.fault.for_s:g}", *groups],
                                         env=self.supervisor.procs.env, start_new_session=True,
                                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)  # fmt: skip
        for host in hosts:
            if host.returncode is None:
                os.killpg(host.process.pid, signal.SIGSTOP)
        self._stopped, self._resume_at = hosts, time.monotonic() + self.fault.for_s
        self.killed_at = t
        names = ", ".join(h.name for h in hosts)
        self.events.note(f"fault injected: stopped {names} (SIGSTOP) at t = {t:.2f} s for {self.fault.for_s:g} s")

    def resume(self) -> None:
        """SIGCONT to what :meth:`_stop_agent` stopped (at once, if the run ends first)."""
        for host in self._stopped:
            if host.returncode is None:
                os.killpg(host.process.pid, signal.SIGCONT)
        if self._stopped:
            self.resumed_at = min(self.link.monitor.latest_stamp_ns) * 1e-9
            self.events.note(f"fault: resumed {', '.join(h.name for h in self._stopped)} (SIGCONT) at "
                             f"t = {self.resumed_at:.2f} s")  # fmt: skip
        if self._resumer is not None:
            self._resumer.kill()
            self._resumer.wait()
            self._resumer = None
        self._stopped = []

    def _kill_simulator(self, t: float, deadline: float, bound: str) -> None:
        sim = self.supervisor.sim
        self.supervisor.victims.append(sim)
        os.killpg(sim.process.pid, signal.SIGKILL)
        self.link.spin_until(lambda: sim.returncode is not None, deadline, f"{sim.name} to be gone", bound)
        self.killed_at = t
        raise RunError(f"fault injection: killed the simulator's process ({sim.name}, SIGKILL) at t = {t:.2f} s: "
                       "the run cannot go on without its robots")  # fmt: skip

    def report(self) -> dict:
        """The fault, and whether the agent's robot stopped. For a killed agent, who held
        after it and who kept going (a robot driven by accelerations brakes when it holds:
        its neighbours' final speeds are reported instead of when their inputs went to
        zero); for a stopped one, the sim time that passed while it was (in lockstep the
        team waits for it: slow is not dead)."""
        scenario, monitor, victim = self.plan.scenario, self.link.monitor, self.fault.agent
        recording = monitor.recording
        at = round(self.killed_at - recording.times[0], 3) if recording.times else self.killed_at
        if self.fault.kind == KILL_SIMULATOR:
            return {"killed": "simulator", "process": self.supervisor.sim.name, "at_s": at}
        key = "killed" if self.fault.kind == KILL_AGENT else "stopped"
        report: dict = {key: scenario.namespaces[victim], "at_s": at}
        if self.fault.kind == STOP_AGENT:
            report["for_s"] = self.fault.for_s
            report["processes"] = [h.name for h in self.supervisor.agents.get(victim) or [self.supervisor.sim]]
            resumed = self.resumed_at if self.resumed_at is not None else self.killed_at
            report["sim_s_while_stopped"] = round(resumed - self.killed_at, 3)
        else:
            report["neighbors"], report["others"] = {}, {}
        final = recording.states[-1]
        for i, ns in enumerate(scenario.namespaces):
            log = monitor.inputs[i]
            if i == victim or self.fault.kind == STOP_AGENT:
                continue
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
        report[f"{key}_robot_final_speed_mps"] = float(abs(final[victim, 3]))
        times, states = recording.arrays()
        if self.fault.kind == STOP_AGENT:  # at rest while its agent was stopped (after, it moves again)
            times, states = times[times <= resumed + 1e-9], states[times <= resumed + 1e-9]
        rest = at_rest_since(times, positions_of(states, scenario.model.dims)[:, victim], self.killed_at)
        report[f"{key}_robot_at_rest_after_s"] = None if rest is None else round(rest - self.killed_at, 3)
        return report

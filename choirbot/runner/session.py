"""One run's live parts, put together: its files, its processes (:mod:`.supervisor`),
the runner's node (:mod:`.monitor`), the watchers, the fault; brought up, stepped,
stopped and reported, in that order (:mod:`choirbot.runner.api` drives it)."""

from __future__ import annotations

import math
import time
from pathlib import Path

from choirbot.core.auth import KEY_FILE_VARIABLE
from choirbot.core.pace import pace_line, pace_report
from choirbot.core.scenario import LARGE_TEAM, save_scenario
from choirbot.core.task_metrics import distance_driven, solve_report, task_report
from choirbot.guidance.figures import LAW_ERRORS, LAW_FIGURES, LAW_HOLDS, SOLVES, TASKS
from choirbot.ros.figures import FIGURES_VARIABLE, GROUP_BUSY, NODES_UP, PUBLISHED, FiguresTail
from choirbot.ros.node import PARAMETER_SERVICES_VARIABLE, ROSOUT_VARIABLE
from choirbot.runner.drawing import Drawing, draw_samples
from choirbot.runner.events import Events
from choirbot.runner.faults import FaultInjector
from choirbot.runner.flight import land_team
from choirbot.runner.monitor import CLOSE_DEADLINE_SEC, Interrupted, MonitorLink
from choirbot.runner.plan import Plan
from choirbot.runner.readiness import GraphReadiness
from choirbot.runner.report import (
    CpuClock,
    failed_laws,
    flight_report,
    group_busy_report,
    held_report,
    performance,
    rehearsal_report,
    rounds_until,
    sample_metrics,
    traffic_report,
)
from choirbot.runner.results import (
    FIGURES,
    LOGS,
    PARAMS_FILE,
    SCENARIO_FILE,
    WORLD_PARAMS_FILE,
    ResultsError,
    write_metrics,
    write_trajectories,
    writing,
)
from choirbot.runner.rosparams import world_parameters, write_params_file
from choirbot.runner.stepping import Stepped, step
from choirbot.runner.supervisor import Supervisor
from choirbot.runner.watchers import RECORDER_SETTLE_SEC, Recorder, Views, Window
from sim_bridge.figures import FLIGHT, PACE

#: Where the runner writes every thread's stack when its teardown is stuck.
STACKS_FILE = "runner-stacks.txt"
POLL_SEC = 0.2  # polling the children costs: a fast run spins often


class Session:
    """A run in a prepared results ``folder``, on DDS domain ``domain_id`` with the
    processes' environment ``env``; ``stop`` fills with the reason when a stop is asked
    for (a signal's name), ``cpu`` counts what the run costs."""

    def __init__(self, plan: Plan, folder: Path, domain_id: int, env: dict[str, str], events: Events,
                 stop: list[str], cpu: CpuClock) -> None:  # fmt: skip
        self.plan, self.folder, self.events, self.stop, self.cpu = plan, folder, events, stop, cpu
        params = plan.node_parameters()
        self.clock_hz: float = params["/simulator"]["clock_rate_hz"]
        self.figures_dir = folder / FIGURES
        with writing(folder):
            self.params_file = write_params_file(folder / PARAMS_FILE, params)
            scenario_file = save_scenario(plan.scenario, folder / SCENARIO_FILE)
            self.figures_dir.mkdir(parents=True, exist_ok=True)
            world = write_params_file(folder / WORLD_PARAMS_FILE, world_parameters(params, plan.scenario))
        self.supervisor = Supervisor(plan, folder / LOGS, self._child_env(env), events, self.params_file,
                                     scenario_file, world)  # fmt: skip
        sc = plan.scenario
        monitor = {
            "namespaces": sc.namespaces,
            "robots": sc.robots,
            "record_inputs": sc.input if plan.fault is not None else None,
            "inputs_signed": plan.law.controller is not None,  # the input topic then goes to a controller, signed
            "holonomic": sc.model.holonomic,
            "step_period_s": None if plan.rehearsal else 1.0 / sc.rate_hz,
            "mocap": plan.rehearsal,
        }
        self.link = MonitorLink(monitor, domain_id, self.check)
        self.views: Views | None = None
        self.window: Window | None = None
        self.recorder: Recorder | None = None
        self.fault = (
            None if plan.fault is None else FaultInjector(plan, self.link, self.supervisor, events, self.figures)
        )
        self.stepped = Stepped()
        self.unpaused_at = 0.0  # wall (monotonic) time sim time started
        self.discovery_s = 0.0  # wall seconds from the last process's nodes to the complete graph
        self._next_poll = 0.0
        self._handed_over = FiguresTail(self.figures_dir)
        self.drawing: Drawing | None = None
        self.closing = False  # the run is over: the processes are going down

    def _child_env(self, env: dict[str, str]) -> dict[str, str]:
        """The processes' environment: the run's, where to hand over their figures, and
        for a team of more than ``LARGE_TEAM`` robots, nodes without parameter services
        or ``/rosout`` (unless the user says otherwise): their endpoints doubled a
        100-robot team's start-up (docs/speed.md)."""
        env = {**env, FIGURES_VARIABLE: str(self.figures_dir)}
        n = self.plan.scenario.n
        if n > LARGE_TEAM and PARAMETER_SERVICES_VARIABLE not in env:
            env[PARAMETER_SERVICES_VARIABLE] = "0"
            self.events.note(f"{n} robots: the nodes start without parameter services, for a faster start-up "
                             f"({PARAMETER_SERVICES_VARIABLE}=1 keeps them)")  # fmt: skip
        if n > LARGE_TEAM and ROSOUT_VARIABLE not in env:
            env[ROSOUT_VARIABLE] = "0"
            self.events.note(f"{n} robots: the nodes log to logs/ alone, not to /rosout ({ROSOUT_VARIABLE}=1 keeps it)")
        return env

    def check(self) -> None:
        """Raise if a stop was asked for, or (polled) a process failed or the window closed."""
        if self.stop:
            raise Interrupted(self.stop[0])
        if time.monotonic() < self._next_poll:
            return
        self._next_poll = time.monotonic() + POLL_SEC
        figures = self.figures()
        if self.window is not None:
            self.window.check(figures)
        self.supervisor.check()

    def figures(self) -> dict[str, dict]:
        """What the run's processes have handed over so far (read as it comes in); says
        at once which agent's law first gave nothing usable, and what."""
        for kind, figures in self._handed_over.new():
            if kind == LAW_HOLDS:  # not those from after the run's end
                for hold in figures.values():
                    if not self.closing or hold["t"] <= self.stepped.sim_s + 1e-9:
                        self.events.warning(f"warning: {hold['agent']}'s law {hold['what']}: holding")
            if kind == LAW_ERRORS:
                for where, what in figures.items():
                    self.events.warning(f"warning: {where}: {what}")
        return self._handed_over.merged

    def start(self) -> float:
        """Bring the whole system up, then unpause; return the wall time it took."""
        plan, link = self.plan, self.link
        t0 = time.monotonic()
        deadline = t0 + plan.startup_timeout_s  # one deadline for the whole start-up
        bound = f"start-up took longer than --startup-timeout {plan.startup_timeout_s:g} s"
        self.views = Views(plan, link.monitor, self.events)
        self.supervisor.start_simulator()
        if plan.gui:
            self.window = Window(self.supervisor, self.params_file)
        if plan.record is not None:
            self.recorder = Recorder(plan, self.supervisor)
        self.check()
        self.supervisor.start_agents()
        if plan.plots:  # they load while the team starts up (one core is free while it runs)
            self.drawing = Drawing(self.folder)
        recorded = self.recorder.topics if self.recorder is not None else ()
        readiness = GraphReadiness(plan, link.monitor, viewer=self.window is not None, recorded=recorded)
        link.spin_until(readiness.complete, deadline, "every agent's nodes and topics", bound)
        self.discovery_s = time.monotonic() - max(self.figures().get(NODES_UP, {}).values(), default=t0)
        if self.recorder is not None:
            # A volatile writer owes nothing to a reader it has not matched: the recorder
            # says when it has matched every publisher; their side follows, given time.
            link.spin_until(lambda: Recorder.ready(self.figures()), deadline, "the recorder", bound)
            settle = time.monotonic() + RECORDER_SETTLE_SEC
            link.spin_until(lambda: time.monotonic() > settle, deadline, "discovery to settle", bound)
        if plan.foxglove_wait:  # as long as it takes: the user is opening Foxglove
            self.events.note(f"waiting for a Foxglove client at {self.views.foxglove.url} (Ctrl-C to stop)")
            link.spin_until(lambda: self.views.foxglove.watched, math.inf, "a Foxglove client", bound)
            deadline = time.monotonic() + plan.startup_timeout_s
        link.call("/unpause_physics", deadline, bound)
        self.unpaused_at = time.monotonic()
        return self.unpaused_at - t0

    def step(self) -> tuple[bool, str]:
        """Run until decided (:func:`choirbot.runner.stepping.step`), on the figures as
        :meth:`check` last read them: no file read per turn of the loop. Then read them
        once more: a law's hold handed over before the end is named before the run's
        end is (a short run can be decided between two reads)."""
        decided = step(self.plan, self.link, self.views, self.fault, self.events, self.stepped, self.unpaused_at,
                       lambda: self._handed_over.merged)  # fmt: skip
        self.figures()
        return decided

    def land(self) -> None:
        """A flying team lands after its run (:func:`choirbot.runner.flight.land_team`)."""
        if self.plan.scenario.model.lands and self.supervisor.simulator_alive:
            land_team(self.plan, self.link, self.events)

    def close(self, achieved: bool, reason: str, exit_when_stuck: bool) -> bool:
        """Stop every process, the runner's own DDS participant first: physics paused
        (robots stand still, and nothing publishes), the runner's views closed, and its
        participant (:meth:`MonitorLink.close`: the agents started elsewhere told the
        run's end, whether it succeeded by what is known now: it ``achieved`` what it
        had to, no law failed; ``reason``) while the whole team is up; then the team,
        then the recorder, which closes its file. False if the runner's participant did
        not close in time."""
        self.closing = True
        try:
            if self.fault is not None:
                self.fault.resume()  # a process stopped by the fault, if the run ended meanwhile
            if self.supervisor.simulator_alive:
                self.link.pause_physics()
            if self.recorder is not None:  # the runner's markers and metric, in the bag too
                from choirbot.ros.spin import deliver_published

                recorder = self.recorder.child
                deliver_published([self.link.monitor], timeout_sec=5.0, give_up=lambda: recorder.returncode is not None)
            if self.views is not None:
                self.views.close()
            end = (achieved and not self._laws_failed(), reason) if self.plan.external_agents else None
            stacks = self.folder / LOGS / STACKS_FILE
            closed = self.link.close(end, stacks, exit_when_stuck)
            if not closed:
                self.events.warning(f"warning: the runner's DDS participant did not close within "
                                    f"{CLOSE_DEADLINE_SEC:g} s (Fast DDS, eProsima/Fast-DDS#6502): left behind, "
                                    f"every thread's stack in {stacks}")  # fmt: skip
            self.supervisor.stop_team()
            self.supervisor.stop_all()
        except BaseException:  # a clean-up cut short (a second Ctrl-C): no process is left
            self.supervisor.kill_all()
            raise
        return closed

    def _laws_failed(self) -> bool:
        """Whether a law of the team failed, by what its processes have handed over so far."""
        figures, until_s = self.figures(), self.stepped.sim_s
        return bool(failed_laws(figures, rounds_until(figures, until_s, 1.0 / self.plan.scenario.rate_hz), until_s))

    def release(self) -> None:
        """After the results are written: the processes that drew them."""
        if self.drawing is not None:
            self.drawing.cancel()

    def report(self, extra: dict) -> dict:
        """Write ``metrics.json`` and the trajectories once closed, then the plots and
        the video (and ``metrics.json`` again, with what they cost); return the metrics.
        ``extra``: what the caller knows (why the run ended, ...)."""
        plan, figures = self.plan, self.figures()  # the run's last moments' too
        recording = self.link.monitor.recording
        times, states = recording.arrays()
        end = self.stepped.end_sample
        if end is not None:  # what the simulator did after the run's end is not the run's
            times, states = times[: end + 1], states[: end + 1]
        metrics = sample_metrics(plan, times, states, figures) if len(times) else {"samples": 0}
        metrics.update(extra)
        metrics["performance"] = performance(plan, self.stepped, self.clock_hz, figures, self.cpu.elapsed())
        if figures.get(GROUP_BUSY):
            metrics["performance"]["groups"] = group_busy_report(plan, figures, self.events)
        if self.supervisor.crashes:
            metrics["crashed"] = self.supervisor.crashes
        metrics.update(held_report(figures, self.stepped.sim_s, 1.0 / plan.scenario.rate_hz, self.events))
        metrics["team_traffic"] = traffic_report(KEY_FILE_VARIABLE in self.supervisor.procs.env, figures)
        if plan.scenario.tasks is not None:
            metrics["tasks"] = task_report(figures.get(SOLVES, {}), figures.get(TASKS, {}), plan.scenario.n,
                                           plan.scenario.rate_hz, until_s=self.stepped.sim_s)  # fmt: skip
            metrics["tasks"]["distance_m"] = distance_driven(states[:, :, :2]) if len(times) else None
        elif plan.law.optimizes:
            metrics["solves"] = solve_report(figures.get(SOLVES, {}), until_s=self.stepped.sim_s)
        if figures.get(LAW_ERRORS):
            metrics["law_errors"] = dict(sorted(figures[LAW_ERRORS].items()))
        if figures.get(FLIGHT):
            metrics["flight"] = flight_report(figures[FLIGHT], self.events)
        if figures.get(LAW_FIGURES):
            metrics["law_figures"] = dict(sorted(figures[LAW_FIGURES].items()))
        if figures.get(PACE, {}).get("segments"):  # a paced run: did it keep its pace?
            metrics["real_time"] = pace_report(figures[PACE]["segments"], figures[PACE]["target"])
            if not metrics["real_time"]["kept"]:
                self.events.warning(f"warning: {pace_line(metrics['real_time'])}")
        if plan.rehearsal:
            metrics["rehearsal"] = rehearsal_report(plan, self.link.monitor.pose_topic("<ns>"), figures)
        if self.fault is not None and self.fault.killed_at is not None:
            metrics["fault"] = self.fault.report()
        if self.recorder is not None and self.recorder.path.exists():
            published = {**figures.get(PUBLISHED, {}), **self.views.markers.published}
            metrics["recording"] = self.recorder.report(published)
        try:
            if len(times):
                write_trajectories(self.folder, times, states, plan.scenario.namespaces)
            write_metrics(self.folder, metrics)
            if self.drawing is not None and len(times):
                error = draw_samples(self.drawing, self.folder, self.events)
                metrics["performance"]["cpu_s"] = round(self.cpu.elapsed(), 2)  # the drawing processes included
                metrics.update({"plot_error": error} if error else {})
                write_metrics(self.folder, metrics)
        except ResultsError as exc:  # the metrics are still the caller's (a sweep's row)
            metrics["results_error"] = str(exc)
            self.events.warning(f"error: {exc}")
        return metrics

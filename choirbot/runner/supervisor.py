"""A run's processes: which process hosts which nodes, by layout; started, watched, stopped.

Layouts (:data:`~choirbot.runner.options.LAYOUTS`): ``single`` (the simulator and every
agent's nodes in one process, one executor), ``per-agent`` (the simulator, and one
process per agent holding its guidance and controller), ``per-node`` (every node its
own process, as ChoiRbot's launch file does), ``groups`` (the simulator, and G processes
each hosting a block of agents, whose neighbour data pass in memory inside a block:
:mod:`choirbot.ros.local_exchange`). With watchdogs, outside ``single`` they
run with the robots, in the simulator's process. Every agent process is the agent host
(:mod:`choirbot.runner.agents`) on the run's saved scenario and parameters.
"""

from __future__ import annotations

import sys
from pathlib import Path

from choirbot.runner.events import Events
from choirbot.runner.monitor import RunError
from choirbot.runner.plan import KILL_AGENT, Plan
from choirbot.runner.processes import Child, ProcessGroup

AGENT = "choirbot.runner.agents"


def module_argv(module: str, *ros_args: str) -> list[str]:
    return [sys.executable, "-m", module, "--ros-args", *ros_args]


def _process(name: str) -> str:
    """A process of the run, by its name: "the team's process", "agent_3's process"."""
    return f"{name}'s process" if name.startswith(("agent", "group")) else f"the {name}'s process"


class Supervisor:
    """Starts the run's processes, tells a failure from what the run did on purpose,
    and stops them all, the team first."""

    def __init__(self, plan: Plan, logs: Path, env: dict[str, str], events: Events,
                 params_file: Path, scenario_file: Path, world_params_file: Path) -> None:  # fmt: skip
        self.plan, self.events = plan, events
        self.params_file, self.scenario_file, self.world_params_file = params_file, scenario_file, world_params_file
        self.procs = ProcessGroup(logs, env)
        self.sim: Child | None = None  # the process hosting the simulator
        self.agents: dict[int, list[Child]] = {}  # the processes hosting each agent's nodes alone
        self.groups: list[Child] = []  # the groups layout's: each hosting a block of agents
        self.required: list[Child] = []  # others that must run to the end (the recorder)
        self.victims: list[Child] = []  # killed on purpose (fault injection)
        self.crashes: list[str] = []  # what keep_going let through

    def start(self, name: str, argv: list[str], *, required: bool = False) -> Child:
        child = self.procs.start(name, argv)
        if required:
            self.required.append(child)
        return child

    def start_simulator(self) -> None:
        """The simulator's process: its own, or (``single``) the one hosting every node."""
        plan = self.plan
        ids = [arg for i in range(plan.scenario.n) for arg in ("--id", str(i))]
        if plan.scenario.watchdog_s is not None and plan.layout != "single":
            # the robots' watchdogs run with the robots, not with their agents
            self.sim = self.procs.start("robots", self.agent_argv(*ids, "--with-simulator", "--node", "watchdog"))
        elif plan.scenario.tasks is not None and plan.layout != "single":  # the task table with the world
            self.sim = self.procs.start("simulator", self.agent_argv("--with-simulator"))
        elif plan.layout != "single" or plan.external_agents:
            self.sim = self.procs.start("simulator", module_argv("sim_bridge.simulator", "--params-file",
                                                                 str(self.params_file)))  # fmt: skip
        else:
            if plan.fault is not None and plan.fault.kind == KILL_AGENT:
                ids += ["--doomed-agent", str(plan.fault.agent)]
            self.sim = self.procs.start("team", self.agent_argv(*ids, "--with-simulator"))

    def agent_argv(self, *options: str) -> list[str]:
        """The agent host on this run's scenario (its agents' parameters come from it),
        and, hosting the simulator, the world's parameters."""
        host = [sys.executable, "-m", AGENT, "--scenario", str(self.scenario_file), *options]
        if self.plan.rehearsal:
            host.append("--deployment")
        world = "--with-simulator" in options
        return [*host, "--ros-args", "--params-file", str(self.world_params_file)] if world else host

    def start_agents(self) -> None:
        """Each agent's processes, by layout (``single``: already running with the simulator)."""
        plan = self.plan
        if plan.external_agents:
            self.events.note(f"waiting for the {plan.scenario.n} agents to be started elsewhere")
            return
        nodes = ["guidance"] + (["controller"] if plan.law.controller is not None else [])
        nodes += ["safety"] if plan.scenario.safety is not None else []
        for g, ids in enumerate(plan.groups):
            doomed = plan.fault is not None and plan.fault.kind == KILL_AGENT and plan.fault.agent in ids
            options = [arg for i in ids for arg in ("--id", str(i))] + ["--in-memory"]
            if plan.batches:  # the group's robots' commands together, the exposed ones' on their own topics too
                options += ["--batch", str(g), f"--expose={','.join(str(i) for i in ids if i in plan.exposed)}"]
            options += ["--doomed-agent", str(plan.fault.agent)] if doomed else []
            self.groups.append(self.procs.start(f"group_{g}", self.agent_argv(*options)))
        for i, ns in enumerate(plan.scenario.namespaces):
            if plan.layout == "per-agent":
                self.agents[i] = [self.procs.start(ns, self.agent_argv("--id", str(i)))]
            elif plan.layout == "per-node":
                self.agents[i] = [
                    self.procs.start(f"{ns}_{node}", self.agent_argv("--id", str(i), "--node", node)) for node in nodes
                ]

    def check(self) -> None:
        """Raise :class:`RunError` for a process that failed, or that had to run and
        ended; with ``keep_going``, an agent's process is reported and let go instead."""
        must_run = [*self.team, *self.required]
        for child in self.procs.failed(must_run=must_run):
            if child.name in self.crashes or child in self.victims:
                continue
            how = child.ended_how()
            held = self.plan.groups[self.groups.index(child)] if child in self.groups else ()
            hosting = f" (hosting {', '.join(self.plan.scenario.namespaces[i] for i in held)})" if held else ""
            # a signal is not in its log: the runner did not send it
            report = f"{_process(child.name)}{hosting} {how}" + (
                ", not by the runner" if how.startswith("was") else f":\n{child.log_tail()}"
            )
            if child is self.sim or child in self.required or not self.plan.keep_going:
                raise RunError(report)
            self.crashes.append(child.name)
            self.events.warning(f"warning (--keep-going): {report}")

    @property
    def team(self) -> list[Child]:
        """The processes of the simulator and of every agent's nodes."""
        agents = [c for children in self.agents.values() for c in children] + self.groups
        return agents + ([self.sim] if self.sim else [])

    def host(self, agent: int) -> Child:
        """The process that hosts ``agent``'s nodes among others': its group's, or
        (``single``) the team's."""
        g = self.plan.group_of(agent)
        return self.sim if g is None else self.groups[g]

    @property
    def simulator_alive(self) -> bool:
        return self.sim is not None and self.sim.returncode is None

    def stop_team(self) -> None:
        """Together: each waits (bounded) for its subscribers' acknowledgements, and a
        killed agent's subscriptions never acknowledge (choirbot.ros.spin.deliver_published)."""
        self.procs.stop(self.team)

    def stop_all(self) -> None:
        self.procs.stop_all()

    def kill_all(self) -> None:
        """At once: for a clean-up cut short."""
        self.procs.stop_all(grace_sec=0.0)

    @property
    def process_count(self) -> int:
        """Long-lived processes of the run, the runner's included."""
        return 1 + (self.sim is not None) + len(self.groups) + sum(len(c) for c in self.agents.values())

"""A run's plan: the scenario and the runner's options, checked once into one immutable object.

:func:`make_plan` takes the options, each checked on its own
(:class:`~choirbot.runner.options.RunOptions`), loads the scenario (or copies the one
given: the caller's object is never changed), applies the options that override it,
resolves its law and checks what depends on both; the :class:`Plan` it returns holds each fact once: the run's
tolerance, hold and duration are its scenario's, nowhere else. Nothing here starts a
process or touches ROS.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from choirbot.core.groups import Groups
from choirbot.core.pipeline import AgentPipeline
from choirbot.core.references import resolved
from choirbot.core.scenario import LARGE_TEAM, Scenario, default_safety, load_scenario
from choirbot.errors import ChoirbotError
from choirbot.ros.group_commands import group_command_topic
from choirbot.ros.group_states import group_state_topic
from choirbot.runner.choices import choose_groups, rehearse
from choirbot.runner.laws import Law, resolve_law
from choirbot.runner.options import OptionError, RunOptions
from choirbot.runner.parameters import agent_pipeline, node_parameters

#: The seed's flagship: what ``run_formation.py`` runs unless told otherwise.
FLAGSHIP = Path(str(resources.files("choirbot_examples") / "scenarios" / "hexagon.yaml"))


#: The faults a run can inject (:mod:`choirbot.runner.faults`).
KILL_AGENT, STOP_AGENT, KILL_SIMULATOR = "kill agent", "stop agent", "kill simulator"


@dataclass(frozen=True)
class Fault:
    """What a run injects at sim time ``at_s`` (``kind``, one of :data:`KILL_AGENT`,
    :data:`STOP_AGENT` and :data:`KILL_SIMULATOR`): to ``agent`` (None for the
    simulator), for ``for_s`` wall seconds (a stop)."""

    kind: str
    agent: int | None
    at_s: float
    for_s: float = 0.0


@dataclass(frozen=True, eq=False)
class Plan:
    """What a run does, decided before it starts.

    ``scenario`` is the plan's own (the options applied, the law's parameters completed)
    and is not changed after planning; ``notes`` and ``facts`` are what the law says of
    it (lines to show, entries for ``metrics.json``), ``warnings`` what it found odd;
    ``rtf`` is the simulator's pace cap (0: none); ``source`` names the scenario file in
    errors ("" for a built scenario); ``duration_from`` where the duration came from
    (``--duration`` or the scenario's ``duration_s``), as the run's end says.
    """

    scenario: Scenario
    law: Law
    layout: str
    rtf: float
    startup_timeout_s: float
    external_agents: bool
    keep_going: bool
    rehearsal: bool
    gui: bool
    plots: bool
    auth: bool = True
    record: Path | None = None
    foxglove: int | None = None
    foxglove_wait: bool = False
    fault: Fault | None = None
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    facts: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    source: str = ""
    duration_from: str = "duration_s"
    #: The ``groups`` layout's processes: each a group of agent ids, in order.
    groups: Groups = ()

    def group_of(self, agent: int) -> int | None:
        """The index of the group that hosts ``agent`` (None: not the groups layout)."""
        return self._group_index.get(agent)

    @cached_property
    def _group_index(self) -> dict[int, int]:
        """Each agent's group, once: readiness asks for every agent's neighbours' at each look."""
        return {i: g for g, ids in enumerate(self.groups) for i in ids}

    @cached_property
    def batches(self) -> bool:
        """Whether each group's robots' commands go to the simulator in one message a
        step, and their states come to the group in one (:mod:`choirbot.ros.group_commands`,
        :mod:`choirbot.ros.group_states`): in lockstep groups, for a robot whose port
        only takes its command (a TurtleBot3, an integrator: not a flyer's Crazyswarm2
        server), with no watchdog of the robot's in between."""
        from sim_bridge.ports import CommandPort

        port = resolved(self.scenario.model.port)
        takes_its_command = isinstance(port, type) and issubclass(port, CommandPort)
        return (self.layout == "groups" and not self.rehearsal and not self.external_agents
                and self.scenario.watchdog_s is None and takes_its_command)  # fmt: skip

    def batch_topics(self, agent: int) -> tuple[str, str]:
        """The topics agent ``agent``'s robot's commands come on and its state goes on
        with its group's ("", "": its own alone)."""
        group = self.group_of(agent)
        return (group_command_topic(group), group_state_topic(group)) if self.batches else ("", "")

    @cached_property
    def exposed(self) -> frozenset[int]:
        """The agents whose robot's odometry and command are on its own topics
        (``/agent_i/odom``, its command's): every one unless the run batches (then those
        are how a robot's data go), and with a fault (its report reads every agent's
        input). Batched, the scenario's ``expose``; without one, every robot of a team of
        up to ``LARGE_TEAM``, none of a larger (docs/large-teams.md)."""
        sc, everyone = self.scenario, frozenset(range(self.scenario.n))
        if not self.batches or self.fault is not None:
            return everyone
        if sc.expose is not None:
            return frozenset(sc.expose)
        return everyone if sc.n <= LARGE_TEAM else frozenset()

    def data_on_dds(self, agent: int) -> bool:
        """Whether agent ``agent``'s neighbour data go on DDS (its wire topic has a
        publisher): in every layout but a batched group's, and there if it is exposed or
        an agent of another group hears it (:meth:`choirbot.ros.local_exchange.LocalExchange.on_dds`)."""
        group = self.group_of(agent)
        return agent in self.exposed or any(self.group_of(j) != group for j in self.scenario.neighbors(agent)[1])

    @cached_property
    def group_topics(self) -> tuple[str, ...]:
        """Every group's commands' and states' topics, when they go batched (none else)."""
        if not self.batches:
            return ()
        return tuple(t for g in range(len(self.groups)) for t in (group_command_topic(g), group_state_topic(g)))

    @property
    def convergence(self):
        """The law's convergence metric (None: it names none)."""
        return self.law.convergence

    @cached_property
    def pipeline(self) -> AgentPipeline:
        """The stages every agent's commands pass through (:mod:`choirbot.core.pipeline`), composed once."""
        return agent_pipeline(self.scenario, self.law)

    def node_parameters(self) -> dict[str, dict]:
        """Every node's ROS parameters for this run (the ``--params-file``)."""
        scenario = self.scenario
        pause_at = self.fault.at_s if self.fault is not None and not self.rehearsal else None  # see faults
        params = node_parameters(scenario, self.law, self.rtf, latched=self.record is not None,
                                 pause_at_sec=pause_at, deployment=self.rehearsal)  # fmt: skip
        if self.gui:
            params["/viewer"] = {"robot": scenario.robot}
        if self.batches:
            commands, states = zip(*(self.batch_topics(i) for i in range(scenario.n)), strict=True)
            exposed = [scenario.robot_name(i) for i in sorted(self.exposed)] or [""]
            params["/simulator"].update(command_batches=list(commands), state_batches=list(states), exposed=exposed)
        return params


def make_plan(scenario: str | Path | Scenario, options: RunOptions) -> Plan:
    """The plan of running ``scenario`` (a file, or a :class:`Scenario`) with ``options``.

    :raises ChoirbotError: for a scenario, law or option that does not fit (a
        :class:`~choirbot.errors.ScenarioError` names the file and the field).
    """
    o = options
    if isinstance(scenario, Scenario):
        if o.L is not None or o.seed is not None:
            raise OptionError("--L and --seed change a scenario file as it is read; this scenario is already built")
        sc, source = copy.deepcopy(scenario), ""
    elif isinstance(scenario, (str, Path)):
        sc, source = load_scenario(scenario, side=o.L, seed=o.seed), str(scenario)
    else:
        raise OptionError(f"a scenario is a scenario file's path or a Scenario, got {type(scenario).__name__}")
    where = f"{source}: " if source else ""
    if o.rate is not None:
        sc.guidance.rate_hz = o.rate
    if o.expose is not None:
        sc.expose = list(o.expose)  # checked with the scenario, as its own
    if o.mode is not None:
        sc.simulator_mode = o.mode
    if o.rehearsal:
        rehearse(sc, rate_given=o.rate is not None)
    if o.safety == "off":
        sc.safety = None
    elif o.safety == "on" and sc.safety is None:
        sc.safety = default_safety(sc.model)
    try:
        sc.validate()
        law = resolve_law(sc)
    except ChoirbotError as exc:
        raise type(exc)(f"{where}{exc}") from None
    if o.rehearsal and law.optimizes:
        raise OptionError(f"{where}{sc.guidance.cls} is an optimisation law: it runs in lockstep only for now, "
                          "and a rehearsal runs its agents on timers (docs/optimisation.md)")  # fmt: skip
    convergence = law.convergence
    for option, key in (("tol", "tolerance_m"), ("hold", "hold_s")):
        given = getattr(o, option) if getattr(o, option) is not None else getattr(sc, key)
        if convergence is None and given is not None:
            raise OptionError(
                f"{where}{key} (or --{option}) was given, but {sc.guidance.cls} names no convergence metric"
            )
        setattr(sc, key, None if convergence is None else (given if given is not None else getattr(convergence, key)))
    if o.duration is not None:
        sc.duration_s = o.duration
    fault = _fault(o, sc)
    layout = "per-agent" if o.rehearsal and o.layout in (None, "single") else (o.layout or "single")
    groups = choose_groups(o, sc, layout)
    notes, facts = law.guidance.scenario_notes(sc)
    if groups and o.groups is None and sc.groups is None:
        notes = [*notes, f"{sc.n} robots: layout groups, {len(groups)} processes, one a core (--layout single: one)"]
    alone = [ns for i, ns in enumerate(sc.namespaces) if not any(sc.neighbors(i))]
    warnings = [f"warning: {', '.join(alone)} hear{'s' if len(alone) == 1 else ''} and tell nobody: "
                "the graph leaves them out"] if alone else []  # fmt: skip
    plan = Plan(
        scenario=sc,
        law=law,
        layout="groups" if groups else layout,
        # watched (a window, Foxglove): as it would go on robots, unless told
        rtf=o.rtf if o.rtf is not None else (1.0 if o.gui or o.foxglove is not None else 0.0),
        startup_timeout_s=float(o.startup_timeout),
        external_agents=o.external_agents,
        keep_going=o.keep_going,
        rehearsal=o.rehearsal,
        gui=o.gui,
        plots=o.plots,
        auth=o.auth,
        record=o.record,
        foxglove=o.foxglove,
        foxglove_wait=o.foxglove_wait,
        fault=fault,
        notes=tuple(notes),
        warnings=tuple(warnings),
        facts=MappingProxyType(dict(facts)),
        source=source,
        duration_from="--duration" if o.duration is not None else "duration_s",
        groups=groups,
    )
    if sc.expose is not None and len(plan.exposed) == sc.n > len(sc.expose):
        why = (
            "a fault's report reads every agent's input"
            if plan.batches
            else (f"in layout {plan.layout} they carry every robot's data")
        )
        plan = replace(plan, warnings=(*plan.warnings, f"warning: expose lists {len(sc.expose)} of the {sc.n} robots, "
                                       f"but every robot's own topics are there ({why})"))  # fmt: skip
    return plan


def _fault(o: RunOptions, sc: Scenario) -> Fault | None:
    """The options' fault, checked against the scenario."""
    for option, agent in (("--kill-agent", o.kill_agent), ("--stop-agent", o.stop_agent)):
        if agent is not None and not 0 <= agent < sc.n:
            raise OptionError(f"{option} must be an agent id in 0..{sc.n - 1}, got {agent}")
    if o.kill_agent is not None:
        fault = Fault(KILL_AGENT, o.kill_agent, float(o.at))
    elif o.stop_agent is not None:
        fault = Fault(STOP_AGENT, o.stop_agent, float(o.at), float(o.stop_for))
    elif o.kill_simulator:
        fault = Fault(KILL_SIMULATOR, None, float(o.at))
    else:
        return None
    if not 0 <= o.at < sc.duration_s:
        raise OptionError(f"--at {o.at:g} must be within the run's duration (0 to {sc.duration_s:g} s)")
    return fault

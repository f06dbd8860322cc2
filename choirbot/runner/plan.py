"""A run's plan: the scenario and the runner's options, checked once into one immutable object.

:class:`RunOptions` holds the options as the user gave them, by the command line's
names (``tol`` is ``--tol``), and checks each on its own as it is made.
:func:`make_plan` loads the scenario (or copies the one given: the caller's object is
never changed), applies the options that override it, resolves its law and checks
what depends on both; the :class:`Plan` it returns holds each fact once: the run's
tolerance, hold and duration are its scenario's, nowhere else. Nothing here starts a
process or touches ROS.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from choirbot.core.scenario import SIMULATOR_MODES, Scenario, default_safety, load_scenario
from choirbot.errors import ChoirbotError
from choirbot.runner.laws import Law, resolve_law
from choirbot.runner.parameters import node_parameters

#: The seed's flagship: what ``run_formation.py`` runs unless told otherwise.
FLAGSHIP = Path(str(resources.files("choirbot_examples") / "scenarios" / "hexagon.yaml"))
LAYOUTS = ("single", "per-agent", "per-node")
#: A rehearsal's guidance rate unless ``rate`` says otherwise: a real TurtleBot3's
#: odometry comes at about 20 Hz, and its commands go out over Wi-Fi.
REHEARSAL_RATE_HZ = 20.0
STARTUP_TIMEOUT_SEC = 60.0


class OptionError(ChoirbotError, ValueError):
    """Raised when a runner option, or a combination of them, cannot be run."""


def real_time_factor(value: str | float) -> float:
    """``rtf``: 'max' is 0 (no cap), as the simulator's ``real_time_factor`` takes it,
    else a positive number of sim seconds per wall second.

    :raises OptionError: for anything else.
    """
    if value == "max":
        return 0.0
    try:
        rtf = float(value)
    except (TypeError, ValueError):
        rtf = math.nan
    if isinstance(value, bool) or not 0 < rtf < math.inf:
        raise OptionError(f"must be 'max' or a positive number, got {value!r}")
    return rtf


@dataclass(frozen=True)
class RunOptions:
    """The runner's options, named as the command line's (``docs/running.md``); None
    leaves a choice to the scenario or the law. Each is checked as the object is made.

    :raises OptionError: naming the option as the command line spells it.
    """

    layout: str | None = None  # "single" unless rehearsing (then "per-agent")
    L: float | None = None
    seed: int | None = None
    tol: float | None = None
    hold: float | None = None
    duration: float | None = None
    rate: float | None = None
    mode: str | None = None
    safety: str | None = None  # "on" or "off"
    rtf: str | float | None = None  # "max", or X sim s per wall s (kept as the simulator's float: max is 0)
    startup_timeout: float = STARTUP_TIMEOUT_SEC
    external_agents: bool = False
    record: Path | None = None
    keep_going: bool = False
    rehearsal: bool = False
    gui: bool = False
    foxglove: int | None = None
    foxglove_wait: bool = False
    kill_agent: int | None = None
    at: float = 5.0
    plots: bool = True
    auth: bool = True  # the team's messages signed and checked (docs/faults.md#authenticated-team-messages)

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.default is not None and not isinstance(f.default, bool) and getattr(self, f.name) is None:
                raise OptionError(f"--{f.name.replace('_', '-')} must be given a value, got None")
        for name in ("external_agents", "keep_going", "rehearsal", "gui", "plots", "foxglove_wait", "auth"):
            if not isinstance(getattr(self, name), bool):
                raise OptionError(f"{name} must be True or False, got {getattr(self, name)!r}")
        _choice("layout", self.layout, LAYOUTS)
        _choice("mode", self.mode, SIMULATOR_MODES)
        _choice("safety", self.safety, ("on", "off"))
        for name in ("tol", "hold", "duration", "rate", "startup_timeout"):
            value = getattr(self, name)
            if value is not None and not (_is_number(value) and value > 0):
                raise OptionError(f"--{name.replace('_', '-')} must be positive, got {value}")
        for name in ("L", "at"):
            if getattr(self, name) is not None and not _is_number(getattr(self, name)):
                raise OptionError(f"--{name} must be a number, got {getattr(self, name)!r}")
        for name in ("seed", "kill_agent", "foxglove"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
                raise OptionError(f"--{name.replace('_', '-')} must be a whole number, got {value!r}")
        if self.rtf is not None:
            try:
                object.__setattr__(self, "rtf", real_time_factor(self.rtf))
            except OptionError as exc:
                raise OptionError(f"argument --rtf: {exc}") from None
        if self.gui and not os.environ.get("DISPLAY"):
            raise OptionError("--gui opens a window, but DISPLAY is not set: run it on a desktop, or under a virtual "
                              "X server (xvfb-run -a ...; docs/watching.md)")  # fmt: skip
        if self.foxglove is not None and not 0 <= self.foxglove < 65536:
            raise OptionError(f"--foxglove PORT must be a port number (0: any free one), got {self.foxglove}")
        if self.foxglove_wait and self.foxglove is None:
            raise OptionError("--foxglove-wait waits for a client of --foxglove: give --foxglove too")
        if self.rehearsal and not self.auth:
            raise OptionError("--no-auth: a rehearsal is a deployment's, and a deployment's team traffic is always "
                              "authenticated")  # fmt: skip
        if self.kill_agent is not None and self.external_agents:
            raise OptionError("--kill-agent needs agents this run starts, not --external-agents")
        if self.record is not None:
            object.__setattr__(self, "record", Path(self.record))

    @classmethod
    def of(cls, options: Mapping[str, Any]) -> RunOptions:
        """From keyword arguments, an unknown name refused by name."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise OptionError(f"unknown runner option(s) {unknown}; the options are {sorted(known)}")
        return cls(**options)


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value is not None and value not in allowed:
        raise OptionError(f"--{name} must be one of {list(allowed)}, got {value!r}")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class Fault:
    """``kill_agent`` at ``at``: the agent's processes (or nodes) killed at that sim time."""

    agent: int
    at_s: float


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

    @property
    def convergence(self):
        """The law's convergence metric (None: it names none)."""
        return self.law.convergence

    def node_parameters(self) -> dict[str, dict]:
        """Every node's ROS parameters for this run (the ``--params-file``)."""
        scenario = self.scenario
        pause_at = self.fault.at_s if self.fault is not None and not self.rehearsal else None  # see faults
        params = node_parameters(scenario, self.law, self.rtf, latched=self.record is not None,
                                 pause_at_sec=pause_at, deployment=self.rehearsal)  # fmt: skip
        if self.gui:
            params["/viewer"] = {"robot": scenario.robot}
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
    if o.mode is not None:
        sc.simulator_mode = o.mode
    if o.rehearsal:
        _rehearse(sc, rate_given=o.rate is not None)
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
    fault = None
    if o.kill_agent is not None:
        if not 0 <= o.kill_agent < sc.n:
            raise OptionError(f"--kill-agent must be an agent id in 0..{sc.n - 1}, got {o.kill_agent}")
        if not 0 <= o.at < sc.duration_s:
            raise OptionError(f"--at {o.at:g} must be within the run's duration (0 to {sc.duration_s:g} s)")
        fault = Fault(o.kill_agent, float(o.at))
    notes, facts = law.guidance.scenario_notes(sc)
    alone = [ns for i, ns in enumerate(sc.namespaces) if not any(sc.neighbors(i))]
    warnings = [f"warning: {', '.join(alone)} hear{'s' if len(alone) == 1 else ''} and tell nobody: "
                "the graph leaves them out"] if alone else []  # fmt: skip
    return Plan(
        scenario=sc,
        law=law,
        layout="per-agent" if o.rehearsal and o.layout in (None, "single") else (o.layout or "single"),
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
    )


def _rehearse(scenario: Scenario, *, rate_given: bool) -> None:
    """What a real deployment changes: TurtleBot3s take TwistStamped, agents take their
    poses from motion capture, every robot (that a zero command stops, or a flyer, which
    its watchdog lands) has a watchdog, and the guidance of a ground robot runs at
    :data:`REHEARSAL_RATE_HZ` (docs/real-robots.md, docs/quadrotors.md)."""
    model = scenario.model
    scenario.enable_stamped_cmd_vel = scenario.enable_stamped_cmd_vel or model.unicycle
    scenario.pose_source = "mocap"
    if scenario.watchdog_s is None and model.input != "acceleration":
        scenario.watchdog_s = model.watchdog_timeout_s
    if not rate_given and not model.flies:  # a flyer's setpoints come at its scenario's rate
        scenario.guidance.rate_hz = REHEARSAL_RATE_HZ

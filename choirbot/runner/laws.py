"""The classes a scenario names, found and checked before anything starts.

``guidance: {class: "module:Class"}``: the module is looked for next to the scenario
file first (``module.py`` there), then among installed packages; ``file.py:Class``
names a file relative to the scenario file. The law's parameters are checked against
its :class:`~choirbot.core.parameters.LawParameter` declarations and completed
(defaults, values derived from the scenario), so that the scenario the run saves holds
every value, and its class as a reference that works from anywhere (a file's absolute
path).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from choirbot.core.metrics import Convergence
from choirbot.core.parameters import law_parameters, resolve_parameters
from choirbot.core.references import load_reference
from choirbot.core.scenario import NodeSpec, Scenario
from choirbot.errors import ScenarioError, where_it_failed


@dataclass
class Law:
    """A scenario's node classes, resolved (see :func:`resolve_law`)."""

    guidance: type
    controller: type | None

    @property
    def convergence(self) -> Convergence | None:
        return self.guidance.convergence

    @property
    def optimizes(self) -> bool:
        """Whether the guidance is an optimisation law (:mod:`choirbot.guidance.optimization`)."""
        from choirbot.guidance.optimization import OptimizationGuidance

        return issubclass(self.guidance, OptimizationGuidance)


def resolve_law(scenario: Scenario) -> Law:
    """Load the scenario's guidance (and controller) class, check and complete their
    parameters in place, and make their references absolute.

    :raises ScenarioError: naming the field: a class not found or of the wrong kind, or
        a parameter unknown, missing or of the wrong type.
    """
    from choirbot.controller import Controller
    from choirbot.guidance import DistributedControlGuidance

    guidance = _resolve(scenario.guidance, scenario, "guidance", DistributedControlGuidance)
    controller = None
    if scenario.controller is not None:
        controller = _resolve(scenario.controller, scenario, "controller", Controller)
    law = Law(guidance, controller)
    computes, takes = guidance.computes, scenario.model.inputs
    if computes is not None and computes not in takes:
        raise ScenarioError(f"{scenario.guidance.cls}: its input is {computes}, but a {scenario.robot} takes "
                            f"{' or '.join(takes)}")  # fmt: skip
    scenario.law_input = computes if computes is not None and len(takes) > 1 else None
    _law_code(f"{scenario.guidance.cls}.check_scenario", guidance.check_scenario, scenario)
    _check_convergence(law, scenario)
    return law


def _law_code(where: str, function, *args):
    """Call a law's own code: what it raises becomes an error that names it."""
    try:
        return function(*args)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
        raise ScenarioError(f"{where} failed: {where_it_failed(exc, __file__)}") from None


def _check_convergence(law: Law, scenario: Scenario) -> None:
    """A law's metric and what goes with it (components, reports, goal, series), tried once on
    the start: a broken one is named now, not at the end of the run."""
    c = law.convergence
    where = f"{scenario.guidance.cls}.convergence"
    if c is None:
        return
    if not isinstance(c, Convergence):
        raise ScenarioError(f"{where} must be a choirbot.guidance.Convergence or None, got {c!r}")
    start = scenario.initial_positions[:, : scenario.model.dims]
    value = _law_code(f"{where}.metric, on the start positions,", c.value, start, scenario, 0.0)
    if not np.isfinite(value):
        raise ScenarioError(f"{where}: its metric is {value} at the start positions, not a finite number")
    for name, call in (("components", c.parts), ("report", c.final_report), ("goal", c.goal_at)):
        if getattr(c, name) is not None:
            _law_code(f"{where}.{name}, on the start positions,", call, start, scenario, 0.0)
    for name in ("record_report", "series"):  # a record of one sample: the start
        if getattr(c, name) is not None:
            _law_code(f"{where}.{name}, on the start,", getattr(c, name), np.zeros(1), start[None], scenario)


def _resolve(spec: NodeSpec, scenario: Scenario, section: str, base: type) -> type:
    cls, spec.cls = load_class(spec.cls, scenario.folder, section)
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise ScenarioError(
            f"{section}.class {spec.cls!r} is not a {base.__name__} (a {section} class subclasses "
            f"{base.__module__.rsplit('.', 1)[0]}.{base.__name__})"
        )
    specs, taken = law_parameters(cls), reserved(cls, section)
    clash = sorted(n for n in specs if n in taken or hasattr(base, n))  # or a method's, attribute's
    if clash:
        raise ScenarioError(
            f"{section}.class {spec.cls!r} declares parameter(s) {clash}: the toolbox's nodes use those names "
            "(for ROS parameters of their own, or attributes): rename them"
        )
    spec.parameters = resolve_parameters(specs, spec.parameters, scenario, f"{section}.parameters")
    return cls


def reserved(cls: type, section: str) -> frozenset[str]:
    """The ROS parameter names a law's parameters may not take: those its node declares
    besides the law's, and those any of the toolbox's nodes of its ``section`` does (the
    runner gives every such node some of them: ``lockstep``, ``signed_output``...), as
    their classes list them (:meth:`~choirbot.ros.node.LeanNode.declared_parameters`)."""
    from choirbot.controller import FullStateController, UnicycleVelocityController
    from choirbot.guidance.optimization import OptimizationGuidance  # a DistributedControlGuidance

    toolbox = {"guidance": (OptimizationGuidance,), "controller": (UnicycleVelocityController, FullStateController)}
    return cls.declared_parameters().union(*(node.declared_parameters() for node in toolbox[section]))


def load_class(reference: str, folder: Path | None, section: str = "guidance") -> tuple[type, str]:
    """The class a ``module:Class`` or ``file.py:Class`` reference names, and the
    reference to save for it (:func:`choirbot.core.references.load_reference`).

    :raises ScenarioError: when the module or class cannot be found or imported.
    """
    return load_reference(reference, folder, f"{section}.class")

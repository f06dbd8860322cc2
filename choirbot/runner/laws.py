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

import importlib
import importlib.util
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from choirbot.core.metrics import Convergence
from choirbot.core.parameters import law_parameters, resolve_parameters
from choirbot.core.scenario import NodeSpec, Scenario
from choirbot.errors import ScenarioError, where_it_failed

#: ROS parameters the toolbox's own guidance and controller nodes declare: a law's
#: parameters must be named otherwise.
RESERVED = {
    "guidance": {"agent_id", "N", "in_neigh", "out_neigh", "lockstep", "update_frequency", "exchange_timeout_sec",
                 "input_topic", "dims", "edge_probability", "edge_seed", "edge_period_sec", "is_leader", "use_sim_time",
                 "graph_diameter", "signed_output"},
    "controller": {"agent_id", "lockstep", "use_sim_time", "enable_stamped_cmd_vel", "input_topic", "signed_output"},
}  # fmt: skip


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
    specs = law_parameters(cls)
    clash = sorted(n for n in specs if n in RESERVED[section] or hasattr(base, n))  # its parameters, methods
    if clash:
        raise ScenarioError(
            f"{section}.class {spec.cls!r} declares parameter(s) {clash}: the toolbox's nodes use those names"
        )
    spec.parameters = resolve_parameters(specs, spec.parameters, scenario, f"{section}.parameters")
    return cls


def load_class(reference: str, folder: Path | None, section: str = "guidance") -> tuple[type, str]:
    """The class a ``module:Class`` or ``file.py:Class`` reference names, and the
    reference to save for it (absolute, for a file).

    :raises ScenarioError: when the module or class cannot be found or imported.
    """
    module_name, _, class_name = reference.partition(":")
    where = f"{section}.class {reference!r}"
    path = None
    if module_name.endswith(".py"):
        path = Path(module_name) if folder is None else folder / module_name
        if not path.is_file():
            raise ScenarioError(f"{where}: no file {path}")
    elif folder is not None and (folder / f"{module_name.replace('.', '/')}.py").is_file():
        path = folder / f"{module_name.replace('.', '/')}.py"
    try:
        module = _module_from_file(path.resolve()) if path is not None else importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if path is None and exc.name is not None and module_name.startswith(exc.name):
            next_to = f"no {module_name}.py next to the scenario ({folder}), and " if folder is not None else ""
            raise ScenarioError(f"{where}: {next_to}no installed module {module_name}") from None
        raise ScenarioError(f"{where}: importing {module_name} failed: {where_it_failed(exc, __file__)}") from None
    except Exception as exc:  # noqa: BLE001 - the user's module may raise anything: name it
        raise ScenarioError(f"{where}: importing {module_name} failed: {where_it_failed(exc, __file__)}") from None
    cls = getattr(module, class_name, None)
    if cls is None:
        raise ScenarioError(f"{where}: module {module_name} ({module.__file__ or 'a folder'}) has no {class_name}")
    return cls, reference if path is None else f"{path.resolve()}:{class_name}"


def _module_from_file(path: Path) -> ModuleType:
    """Import a law's file (once), with its folder on the path so that it imports its
    neighbours as it would when run from there."""
    name = f"choirbot_law_{path.stem}_{zlib.crc32(str(path).encode()):08x}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    if str(path.parent) not in sys.path:
        sys.path.append(str(path.parent))  # after everything else: it shadows nothing
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module

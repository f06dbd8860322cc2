"""Saving a scenario as a scenario file, every value explicit: the file a run keeps of
the scenario it ran, which :func:`~choirbot.core.scenario.parse.load_scenario` reads back
as the same scenario.

The file holds the top-level fields of :data:`~choirbot.core.scenario.fields.FILE_FIELDS`
in their order: a plain field as the scenario holds it, a section as its writer here
spells it out (the target's positions, the graph's adjacency, or a large undirected
graph's edges, the law's parameters as given).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any

from choirbot.core.graphs import edges
from choirbot.core.scenario.fields import FILE_FIELDS, Kind
from choirbot.core.scenario.spec import Scenario
from choirbot.core.yaml_files import plain_yaml

#: Graphs of more agents than this are saved as their edges (when undirected): an
#: adjacency matrix is N squared numbers, a thousand robots' a million, and reading
#: them back took every process of such a run seconds.
LARGEST_MATRIX = 24


def _graph(scenario: Scenario) -> dict[str, Any]:
    a = scenario.adjacency.astype(int)
    graph: dict[str, Any]
    if len(a) > LARGEST_MATRIX and (a == a.T).all():
        graph = {"edges": [list(e) for e in edges(a)]}
    else:
        graph = {"adjacency": a.tolist()}
    if scenario.edge_probability < 1:
        graph["time_varying"] = {"p": scenario.edge_probability, "seed": scenario.edge_seed,
                                 "period_s": scenario.edge_period_s}  # fmt: skip
    return graph


def _target(scenario: Scenario) -> dict[str, Any] | None:
    return None if scenario.target is None else {"positions": scenario.target[:, : scenario.model.dims].tolist()}


def _controller(scenario: Scenario) -> dict[str, Any] | str:
    c = scenario.controller
    return "none" if c is None else {"class": c.cls, "parameters": c.parameters}


#: Each section's writer: its value in the file, None to leave it out.
_WRITERS: dict[str, Callable[[Scenario], Any]] = {
    "robot": lambda s: s.robot,
    "target": _target,
    "graph": _graph,
    "safety": lambda s: None if s.safety is None else dict(vars(s.safety)),
    "watchdog": lambda s: None if s.watchdog_s is None else {"timeout_s": s.watchdog_s},
    "tasks": lambda s: None if s.tasks is None else s.tasks.as_dict(),
    "initial": lambda s: {"positions": s.initial_positions.tolist(), "yaws": s.initial_yaws.tolist()},
    "guidance": lambda s: {"class": s.guidance.cls, "rate_hz": s.guidance.rate_hz, "parameters": s.guidance.parameters},
    "controller": _controller,
    "takeoff_height_m": lambda s: s.takeoff_height_m,
}


def _default(name: str) -> Any:
    """The value :class:`Scenario` gives its field ``name`` when it is not given one."""
    spec = next(f for f in fields(Scenario) if f.name == name)
    return spec.default_factory() if spec.default is MISSING else spec.default


def save_scenario(scenario: Scenario, path: Path) -> Path:
    """Write a scenario with every value explicit (positions, matrices, the law's
    parameters as given), so that :func:`~choirbot.core.scenario.parse.load_scenario`
    reads back the same scenario."""
    doc: dict[str, Any] = {}
    for f in FILE_FIELDS:
        if f.kind is Kind.IMPLIED:
            continue
        value = _WRITERS[f.name](scenario) if f.kind is Kind.SECTION else getattr(scenario, f.name)
        if value is not None and not (f.sparse and value == _default(f.name)):
            doc[f.name] = value
    path.write_text(plain_yaml(doc))
    return path

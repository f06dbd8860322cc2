"""Reading a scenario file: the document, checked field by field, becomes a
:class:`~choirbot.core.scenario.spec.Scenario`.

A file says things the short way (``target: {hexagon: {side: 3}}``, ``graph: generated``,
``safety: on``) and the parser of each section turns them into what the scenario holds,
refusing what it cannot read with an error naming the field; the top-level fields are
those of :mod:`choirbot.core.scenario.fields`. Sweeps read their scenario documents
here too (:mod:`choirbot.sweep.spec`).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from choirbot.core import graphs
from choirbot.core.parameters import number
from choirbot.core.robots import TURTLEBOT3_BURGER, RobotModel, robot_model
from choirbot.core.scenario.fields import COPIED, FIELDS, TIMES
from choirbot.core.scenario.spec import (
    DEFAULT_EDGE_PERIOD_S,
    DEFAULT_RATE_HZ,
    SAFETY_FIELDS,
    NodeSpec,
    SafetySpec,
    Scenario,
    default_safety,
)
from choirbot.core.shapes import grid, hexagon_corners, polygon
from choirbot.core.tasks import task_spec
from choirbot.core.yaml_files import read_yaml
from choirbot.errors import ScenarioError


def scenario_document(path: Path) -> Any:
    """A scenario file as parsed, named after itself if it names nothing (``swap.yaml``: ``swap``).

    :raises ScenarioError: for a file that cannot be read or parsed.
    """
    doc = read_yaml(path, "scenario")
    if isinstance(doc, dict) and "name" not in doc:
        doc = {"name": re.sub(r"[^\w.-]", "_", path.stem), **doc}
    return doc


def load_scenario(path: str | Path, *, side: float | None = None, seed: int | None = None) -> Scenario:
    """Read a scenario file; ``side`` and ``seed`` override a hexagon target's side and
    the start perturbation's seed (the seed launch file's ``L`` and ``seed``). A file
    without a ``name`` is named after itself (:func:`scenario_document`).

    :raises ScenarioError: naming the file and the field.
    """
    path = Path(path)
    doc = scenario_document(path)
    try:
        return scenario_from_dict(doc, side=side, seed=seed, folder=path.resolve().parent)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def scenario_from_dict(
    doc: Any, *, side: float | None = None, seed: int | None = None, folder: Path | None = None
) -> Scenario:
    """Build a scenario from a parsed scenario file (see :func:`load_scenario`)."""
    if not isinstance(doc, dict):
        raise ScenarioError("a scenario must be a mapping of fields")
    unknown = sorted(set(doc) - FIELDS)
    if unknown:
        hint = ""
        if {"gain", "guidance_rate_hz", "distances"} & set(unknown):
            hint = (
                " (a scenario names its law now: guidance: {class: choirbot.guidance:FormationControlGuidance, "
                "rate_hz: 100, parameters: {gain: 0.1}})"
            )
        raise ScenarioError(f"unknown field(s) {unknown}; expected some of {sorted(FIELDS)}{hint}")
    target, amplitude = (None, None)
    if "target" in doc:
        target, amplitude = _field("target", _target, _get(doc, "target", dict), side)
    elif side is not None:
        raise ScenarioError("a hexagon side (--L) was given but the scenario has no target")
    n = _team_size(doc, target)
    adjacency = _field("graph", _graph, doc.get("graph"), n, doc.get("target"))
    probability, edge_seed, edge_period = _field("graph", _time_varying, doc.get("graph"))
    positions, yaws = _field("initial", _initial, _get(doc, "initial", dict), n, target, amplitude, seed)
    model, robot = robot_model(doc.get("robot", TURTLEBOT3_BURGER.name), folder)
    extra: dict[str, Any] = {"robot": robot, **{k: doc[k] for k in COPIED if k in doc}}
    extra.update({key: _number(key, doc[key]) for key in TIMES if key in doc})
    if "takeoff_height_m" in doc:
        extra["takeoff_height_m"] = _takeoff_height(doc["takeoff_height_m"])
    return Scenario(
        adjacency=adjacency,
        initial_positions=positions,
        initial_yaws=yaws,
        target=target,
        guidance=_field("guidance", _guidance, _get(doc, "guidance", dict)),
        controller=_controller(doc.get("controller"), model),
        edge_probability=probability,
        edge_seed=edge_seed,
        edge_period_s=edge_period,
        safety=_safety(doc.get("safety", "off"), model),
        watchdog_s=_watchdog(doc.get("watchdog", "off"), model),
        tasks=_field("tasks", task_spec, doc.get("tasks")),
        folder=folder,
        **extra,
    )


def _takeoff_height(spec: Any) -> float | list[float]:
    """``takeoff_height_m``: one height for the team, or a list of one per flyer."""
    if isinstance(spec, list):
        return [_number("takeoff_height_m", v) for v in spec]
    return _number("takeoff_height_m", spec)


def _field(name: str, parse: Any, spec: Any, *args: Any) -> Any:
    """Run one section's parser; a value of the wrong kind deep inside becomes a named error."""
    try:
        return parse(spec, *args)
    except ScenarioError:
        raise
    except (TypeError, ValueError, AttributeError, KeyError) as exc:
        raise ScenarioError(f"'{name}' is malformed ({type(exc).__name__}: {exc}): {spec!r}") from None


def _get(doc: dict, key: str, kind: type) -> Any:
    if key not in doc:
        raise ScenarioError(f"missing field '{key}'")
    if not isinstance(doc[key], kind):
        raise ScenarioError(f"'{key}' must be a {kind.__name__}, got {doc[key]!r}")
    return doc[key]


def _number(name: str, value: Any) -> float:
    return number(value, name)


def _count(name: str, value: Any) -> int:
    return number(value, name, integer=True)


def _keys(section: str, spec: Any, allowed: set[str], *, one_of: set[str] = frozenset()) -> None:
    """:raises ScenarioError: for a section that is not a mapping, holds an unknown key,
    or not exactly one of ``one_of`` (when given)."""
    if not isinstance(spec, dict):
        raise ScenarioError(f"'{section}' must be a mapping, got {spec!r}")
    unknown = sorted(set(spec) - allowed - one_of)
    if unknown:
        raise ScenarioError(f"{section}: unknown field(s) {unknown}; expected some of {sorted(allowed | one_of)}")
    chosen = sorted(set(spec) & one_of)
    if one_of and len(chosen) != 1:
        raise ScenarioError(f"{section} must hold exactly one of {sorted(one_of)}, got {chosen or 'none'}")


def _matrix(name: str, value: Any, columns: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"'{name}' must be a list of rows of numbers, got {value!r}") from None
    if array.ndim != 2 or (columns is not None and array.shape[1] not in columns):
        raise ScenarioError(f"'{name}' must be a list of rows of numbers, got shape {array.shape}")
    return array


def _team_size(doc: dict, target: np.ndarray | None) -> int:
    """N: from the target, else ``N``, else the initial positions; all must agree."""
    initial = doc.get("initial")
    given = initial.get("positions") if isinstance(initial, dict) else None
    counts = {"N": doc.get("N"), "target": None if target is None else len(target)}
    counts["initial.positions"] = len(given) if isinstance(given, list) else None
    known = {k: v for k, v in counts.items() if v is not None}
    if not known:
        raise ScenarioError("the team size is unknown: give 'N', a 'target' or 'initial.positions'")
    if "N" in known and (isinstance(known["N"], bool) or not isinstance(known["N"], int) or known["N"] < 1):
        raise ScenarioError(f"N must be a positive integer, got {known['N']!r}")
    if len(set(known.values())) > 1:
        raise ScenarioError(
            " but ".join(f"N = {v}" if k == "N" else f"{k} has {v} positions" for k, v in known.items())
        )
    return next(iter(known.values()))


def _target(spec: dict, side: float | None) -> tuple[np.ndarray, float | None]:
    """Target positions (N, 3) and the default perturbation amplitude (side / 3 for a hexagon)."""
    _keys("target", spec, set(), one_of={"hexagon", "polygon", "grid", "positions"})
    for shape, fields in (("hexagon", {"side"}), ("polygon", {"n", "side"}), ("grid", {"rows", "cols", "spacing"})):
        if shape in spec:
            _keys(f"target.{shape}", spec[shape], fields)
    if "hexagon" in spec:
        side = _number("target.hexagon.side", spec["hexagon"].get("side")) if side is None else side
        if not np.isfinite(side) or side <= 0:
            raise ScenarioError(f"target.hexagon.side (L) must be a positive number of metres, got {side}")
        return hexagon_corners(side), side / 3
    if side is not None:
        raise ScenarioError("a hexagon side (--L) was given but the target is not a hexagon")
    if "polygon" in spec:
        n, side = (
            _count("target.polygon.n", spec["polygon"]["n"]),
            _number("target.polygon.side", spec["polygon"]["side"]),
        )
        if n < 3 or not side > 0:
            raise ScenarioError(f"target.polygon needs n >= 3 and a positive side, got n = {n}, side = {side}")
        xy = polygon(n, side)
    elif "grid" in spec:
        g = spec["grid"]
        rows, cols = _count("target.grid.rows", g["rows"]), _count("target.grid.cols", g["cols"])
        spacing = _number("target.grid.spacing", g["spacing"])
        if rows < 2 or cols < 2 or not spacing > 0:
            raise ScenarioError(f"target.grid needs rows, cols >= 2 and a positive spacing, got {g!r}")
        xy = grid(rows, cols, spacing)
    else:
        xy = _matrix("target.positions", spec["positions"], columns=(2, 3))  # in 3-D for a flying team
    return np.column_stack([xy, np.zeros(len(xy))])[:, :3], None


GRAPHS = ("adjacency", "edges", "generated", "ring", "complete", "random")


def _graph(spec: Any, n: int, target_spec: Any) -> np.ndarray:
    """The adjacency of ``graph``: a name (``ring``, ``complete``, ``generated``) or a
    mapping with one of :data:`GRAPHS` (and optionally ``time_varying``)."""
    if spec is None:
        raise ScenarioError("missing field 'graph'")
    if isinstance(spec, str):
        if spec in ("random", "adjacency", "edges"):
            example = {"random": "{random: {p: 0.3, seed: 1}}", "adjacency": "{adjacency: [[0, 1], [1, 0]]}",
                       "edges": "{edges: [[0, 1], [1, 2]]}"}[spec]  # fmt: skip
            raise ScenarioError(f"graph: {spec} needs its values, e.g. graph: {example}")
        spec = {spec: True}
    if not isinstance(spec, dict):
        raise ScenarioError(f"graph must be one of {list(GRAPHS)} or a mapping, got {spec!r}")
    kinds = [k for k in spec if k != "time_varying"]
    if len(kinds) != 1 or kinds[0] not in GRAPHS:
        raise ScenarioError(
            f"graph must hold one of {list(GRAPHS)} (and optionally time_varying: {{p, seed, period_s}}), got {spec!r}"
        )
    kind, value = kinds[0], spec[kinds[0]]
    if kind == "adjacency":
        adjacency = _matrix("graph.adjacency", value)
        if adjacency.shape != (n, n):
            raise ScenarioError(f"graph.adjacency must be {n} x {n} (N = {n}), got shape {adjacency.shape}")
        graphs.validate_adjacency(adjacency)  # before the cast: 0.5 is not an edge, nor is it none
        return adjacency.astype(int)
    if kind == "edges":
        for edge in value:
            ids = [k for k in edge if isinstance(k, int) and not isinstance(k, bool) and 0 <= k < n]
            if len(edge) != 2 or len(ids) != 2 or edge[0] == edge[1]:
                raise ScenarioError(f"graph.edges entry {edge!r} must be two different agent ids in 0..{n - 1}")
        return graphs._from_edges(n, value)
    if kind == "random":
        _keys("graph.random", value, {"seed"}, one_of={"p"})
        return graphs.random_connected(
            n, _number("graph.random.p", value["p"]), _count("graph.random.seed", value.get("seed", 0))
        )
    if kind == "ring":
        return graphs.ring(n)
    if kind == "complete":
        return graphs.complete(n)
    # generated: a rigid graph of bounded degree suited to the target
    if isinstance(target_spec, dict) and "grid" in target_spec:
        return graphs.triangulated_grid_graph(int(target_spec["grid"]["rows"]), int(target_spec["grid"]["cols"]))
    return graphs.henneberg_graph(n)


def _time_varying(spec: Any) -> tuple[float, int, float]:
    """``graph.time_varying: {p, seed, period_s}``: each edge up with probability p, drawn
    again every ``period_s`` of sim time."""
    if not isinstance(spec, dict) or "time_varying" not in spec:
        return 1.0, 0, DEFAULT_EDGE_PERIOD_S
    value = spec["time_varying"]
    _keys("graph.time_varying", value, {"seed", "period_s"}, one_of={"p"})
    period = _number("graph.time_varying.period_s", value.get("period_s", DEFAULT_EDGE_PERIOD_S))
    return _number("graph.time_varying.p", value["p"]), _count("graph.time_varying.seed", value.get("seed", 0)), period


def _initial(
    spec: dict, n: int, target: np.ndarray | None, amplitude: float | None, seed: int | None
) -> tuple[np.ndarray, np.ndarray]:
    _keys("initial", spec, {"yaws"}, one_of={"positions", "perturbation"})
    yaws = np.array(spec.get("yaws", np.zeros(n)), dtype=float)
    if yaws.shape != (n,):
        raise ScenarioError(f"initial.yaws must hold N = {n} headings (rad), got {spec.get('yaws')!r}")
    if "positions" in spec:
        if seed is not None:
            raise ScenarioError("a seed (--seed) was given but initial positions are given explicitly")
        xy = _matrix("initial.positions", spec["positions"], columns=(2, 3))
        return np.column_stack([xy, np.zeros(len(xy))])[:, :3], yaws
    if "perturbation" in spec:
        if target is None:
            raise ScenarioError("initial.perturbation perturbs the target, but it has no target")
        p = spec["perturbation"]
        _keys("initial.perturbation", p, {"seed", "amplitude_m"})
        amplitude = _number("initial.perturbation.amplitude_m", p["amplitude_m"]) if "amplitude_m" in p else amplitude
        if amplitude is None:
            raise ScenarioError("initial.perturbation.amplitude_m is required unless the target is a hexagon")
        if not amplitude >= 0:
            raise ScenarioError(f"initial.perturbation.amplitude_m must not be negative, got {amplitude}")
        seed = _count("initial.perturbation.seed", p.get("seed", 1)) if seed is None else seed
        # the seed launch file's np.random.seed(seed) draw, exactly, without reseeding the process's RNG
        return target + np.random.RandomState(seed).uniform(-amplitude, amplitude, (n, 3)), yaws


def _safety(spec: Any, model: RobotModel) -> SafetySpec | None:
    """``safety``: ``off`` (the default), ``on`` (:func:`default_safety`), or a mapping
    of :class:`SafetySpec`'s fields (the others default as with ``on``)."""
    if spec in ("off", False):
        return None
    if spec in ("on", True):
        return default_safety(model)
    _keys("safety", spec, set(SAFETY_FIELDS))
    return SafetySpec(**{**vars(default_safety(model)), **spec})


def _watchdog(spec: Any, model: RobotModel) -> float | None:
    """``watchdog``: ``off`` (the default), ``on`` (the robot's default timeout), or
    ``{timeout_s: T}``; the timeout in wall seconds (see :mod:`choirbot.safety.watchdog`)."""
    if spec in ("off", False):
        return None
    default = model.watchdog_timeout_s
    if spec in ("on", True):
        return default
    _keys("watchdog", spec, {"timeout_s"})
    return _number("watchdog.timeout_s", spec.get("timeout_s", default))


def _guidance(spec: dict) -> NodeSpec:
    node = _node_spec("guidance", spec, ("class", "rate_hz", "parameters"))
    node.rate_hz = _number("guidance.rate_hz", spec.get("rate_hz", DEFAULT_RATE_HZ))
    return node


def _controller(spec: Any, model: RobotModel) -> NodeSpec | None:
    """``controller``: a class and parameters, ``none``, or absent (the robot's default)."""
    if spec == "none":
        return None
    if spec is None:
        default = model.default_controller
        return None if default is None else NodeSpec(default)
    if not isinstance(spec, dict):
        raise ScenarioError(f"controller must be a mapping (class, parameters) or 'none', got {spec!r}")
    return _node_spec("controller", spec, ("class", "parameters"))


def _node_spec(section: str, spec: dict, allowed: tuple[str, ...]) -> NodeSpec:
    """A guidance's or a controller's ``class`` and ``parameters`` (of the ``allowed`` fields)."""
    unknown = sorted(set(spec) - set(allowed))
    if unknown:
        raise ScenarioError(f"{section}: unknown field(s) {unknown}; expected {', '.join(allowed)}")
    cls = spec.get("class")
    if not isinstance(cls, str) or cls.count(":") != 1 or not all(cls.split(":")):
        raise ScenarioError(f"{section}.class must be 'module:Class' (or 'file.py:Class'), got {cls!r}")
    parameters = spec.get("parameters", {}) or {}
    if not isinstance(parameters, dict):
        raise ScenarioError(f"{section}.parameters must be a mapping of names to values, got {parameters!r}")
    return NodeSpec(cls, dict(parameters))

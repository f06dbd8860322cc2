"""Formation scenarios: the seed's hexagon in code, and any scenario from a YAML file.

A scenario file holds what the seed's launch file computes (see
``choirbot_examples/scenarios/hexagon.yaml`` for the commented layout). Every field is
checked before anything starts; errors name the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from choirbot.core.formation import (
    distances_from_shape,
    grid,
    henneberg_graph,
    neighbors,
    polygon,
    triangulated_grid_graph,
    validate_distances,
)
from choirbot.core.unicycle import BURGER_FOOTPRINT_RADIUS_M as FOOTPRINT_RADIUS_M
from choirbot.errors import ScenarioError


@dataclass
class FormationScenario:
    """Everything a formation run needs to know before it starts.

    Arrays have one row per robot; ``weights[i, j]`` is the desired distance d_ij (m,
    0 where i and j are not neighbours); ``initial_positions`` are (x, y, z) in metres.
    """

    adjacency: np.ndarray
    weights: np.ndarray
    initial_positions: np.ndarray
    target: np.ndarray
    initial_yaws: np.ndarray = field(default=None)  # type: ignore[assignment]
    gain: float = 0.1
    guidance_rate_hz: float = 100.0
    name: str = "formation"
    robot: str = "turtlebot3_burger"
    tolerance_m: float = 0.05
    hold_sec: float = 2.0
    duration_sec: float = 120.0
    simulator_mode: str = "dynamic"

    def __post_init__(self) -> None:
        n = self.adjacency.shape[0]
        if self.initial_yaws is None:
            self.initial_yaws = np.zeros(n)
        self.validate()

    @property
    def namespaces(self) -> list[str]:
        """Robot i lives in ``agent_i``: the communicator addresses neighbours by id."""
        return [f"agent_{i}" for i in range(self.n)]

    @property
    def n(self) -> int:
        return int(self.adjacency.shape[0])

    def neighbors(self, agent_id: int) -> tuple[list[int], list[int]]:
        return neighbors(self.adjacency, agent_id)

    def validate(self) -> None:
        """:raises ScenarioError: naming the inconsistent field and value."""
        validate_distances(self.adjacency, self.weights)
        n = self.n
        for name in ("initial_positions", "target"):
            value = getattr(self, name)
            if value.shape[0] != n:
                raise ScenarioError(f"{name} has {value.shape[0]} rows but N = {n}")
        for i in range(n):
            if not np.any(self.adjacency[i]):
                raise ScenarioError(f"agent {i} has no neighbour in the graph: it could never move in formation")
        for name in ("initial_positions", "initial_yaws", "target"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ScenarioError(f"{name} must hold finite numbers, got {getattr(self, name).tolist()}")
        xy = self.initial_positions[:, :2]
        for i in range(n):
            for j in range(i + 1, n):
                gap = float(np.linalg.norm(xy[i] - xy[j]))
                if gap < 2 * FOOTPRINT_RADIUS_M:
                    raise ScenarioError(
                        f"initial_positions of {self.namespaces[i]} and {self.namespaces[j]} are {gap:.3f} m apart: "
                        f"robots would overlap (less than two footprint radii, {2 * FOOTPRINT_RADIUS_M} m)"
                    )
        if self.robot not in ROBOTS:
            raise ScenarioError(f"robot must be one of {ROBOTS}, got {self.robot!r}")
        if self.simulator_mode not in SIMULATOR_MODES:
            raise ScenarioError(f"simulator_mode must be one of {SIMULATOR_MODES}, got {self.simulator_mode!r}")
        for name in ("gain", "guidance_rate_hz", "tolerance_m", "hold_sec", "duration_sec"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ScenarioError(f"{name} must be positive, got {value}")


ROBOTS = ("turtlebot3_burger",)
#: The simulator's worlds (``sim_bridge.world.WORLDS``): wheels and contacts, or unicycles.
SIMULATOR_MODES = ("dynamic", "kinematic")


def hexagon_corners(side: float) -> np.ndarray:
    """The seed's hexagon corners (6, 3), in its order, centred at the origin."""
    a = side / 2
    b = np.sqrt(3) * a
    return np.array([[-b, a, 0], [0, 2 * a, 0], [b, a, 0], [b, -a, 0], [0, -2 * a, 0], [-b, -a, 0]])


def seed_hexagon(side: float = 3.0, seed: int = 1) -> FormationScenario:
    """The seed's flagship: six robots, hexagon sides and long diagonals as edges.

    Start positions are the corners perturbed by ``np.random.seed(seed);
    np.random.uniform(-L/3, L/3, (6, 3))``, as in the seed's launch file (z included,
    though a ground robot ignores it).
    """
    if not np.isfinite(side) or side <= 0:
        raise ScenarioError(f"L (hexagon side) must be a positive number of metres, got {side}")
    adjacency = np.array([[(i + j) % 2 for j in range(6)] for i in range(6)])
    L = side
    weights = np.array(
        [
            [0, L, 0, 2 * L, 0, L],
            [L, 0, L, 0, 2 * L, 0],
            [0, L, 0, L, 0, 2 * L],
            [2 * L, 0, L, 0, L, 0],
            [0, 2 * L, 0, L, 0, L],
            [L, 0, 2 * L, 0, L, 0],
        ],
        dtype=float,
    )
    corners = hexagon_corners(side)
    np.random.seed(seed)
    start = corners + np.random.uniform(-side / 3, side / 3, (6, 3))
    return FormationScenario(adjacency=adjacency, weights=weights, initial_positions=start, target=corners)


#: Teams of more robots than this run in the kinematic world, at a lower guidance rate
#: (measured: ``scripts/bench_formation.py``).
LARGE_TEAM = 24


def team_scenario(n: int, *, spacing: float = 2.0, seed: int = 1) -> FormationScenario:
    """A generated N-robot scenario: a grid target as square as N allows (a regular
    polygon when N is prime), a rigid graph of bounded degree, starts perturbed by up to
    a quarter of the spacing. Large teams (N > ``LARGE_TEAM``) get the kinematic world
    and a 10 Hz guidance; smaller ones wheels and 100 Hz, as the seed."""
    if n < 3:
        raise ScenarioError(f"a formation needs at least 3 robots, got N = {n}")
    rows = max(r for r in range(1, int(np.sqrt(n)) + 1) if n % r == 0)
    if rows > 1:
        target: dict = {"grid": {"rows": rows, "cols": n // rows, "spacing": spacing}}
        name = f"grid{rows}x{n // rows}"
    else:
        target, name = {"polygon": {"n": n, "side": spacing}}, f"polygon{n}"
    large = n > LARGE_TEAM
    return scenario_from_dict(
        {
            "name": name,
            "target": target,
            "graph": "generated",
            "initial": {"perturbation": {"seed": seed, "amplitude_m": spacing / 4}},
            "guidance_rate_hz": 10.0 if large else 100.0,
            "simulator_mode": "kinematic" if large else "dynamic",
            "duration_s": 120.0,
        }
    )


def save_scenario(scenario: FormationScenario, path: Path) -> Path:
    """Write a scenario with every value explicit (positions, matrices), so that
    :func:`load_scenario` reads back exactly the same scenario."""
    doc = {
        "name": scenario.name,
        "robot": scenario.robot,
        "target": {"positions": scenario.target[:, :2].tolist()},
        "graph": {"adjacency": scenario.adjacency.astype(int).tolist()},
        "distances": scenario.weights.tolist(),
        "initial": {"positions": scenario.initial_positions.tolist(), "yaws": scenario.initial_yaws.tolist()},
        "gain": scenario.gain,
        "guidance_rate_hz": scenario.guidance_rate_hz,
        "tolerance_m": scenario.tolerance_m,
        "hold_s": scenario.hold_sec,
        "duration_s": scenario.duration_sec,
        "simulator_mode": scenario.simulator_mode,
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    return path


def load_scenario(path: str | Path, *, side: float | None = None, seed: int | None = None) -> FormationScenario:
    """Read a scenario file; ``side`` and ``seed`` override a hexagon target's side and
    the start perturbation's seed (the seed launch file's ``L`` and ``seed``).

    :raises ScenarioError: naming the file and the field.
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None
    try:
        return scenario_from_dict(doc, side=side, seed=seed)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def scenario_from_dict(doc: Any, *, side: float | None = None, seed: int | None = None) -> FormationScenario:
    """Build a scenario from a parsed scenario file (see :func:`load_scenario`)."""
    if not isinstance(doc, dict):
        raise ScenarioError("a scenario must be a mapping of fields")
    known = {"name", "robot", "N", "target", "graph", "distances", "initial", "gain", "guidance_rate_hz",
             "tolerance_m", "hold_s", "duration_s", "simulator_mode"}  # fmt: skip
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ScenarioError(f"unknown field(s) {unknown}; expected some of {sorted(known)}")
    target, default_amplitude = _field("target", _target, _get(doc, "target", dict), side)
    n = len(target)
    if "N" in doc and doc["N"] != n:
        raise ScenarioError(f"N = {doc['N']} but target has {n} positions")
    if doc.get("graph") == "generated":
        adjacency = _generated_graph(doc["target"], n)
    else:
        adjacency = _field("graph", _adjacency, _get(doc, "graph", dict), n)
    distances = doc.get("distances", "from_target")
    if distances == "from_target":
        weights = distances_from_shape(adjacency, target[:, :2])
    else:
        weights = _matrix("distances", distances)
    positions, yaws = _field("initial", _initial, _get(doc, "initial", dict), target, default_amplitude, seed)
    extra = {k: doc[k] for k in ("name", "robot", "simulator_mode") if k in doc}
    for key, attr in (("gain", "gain"), ("guidance_rate_hz", "guidance_rate_hz"), ("tolerance_m", "tolerance_m"),
                      ("hold_s", "hold_sec"), ("duration_s", "duration_sec")):  # fmt: skip
        if key in doc:
            extra[attr] = _number(key, doc[key])
    return FormationScenario(
        adjacency=adjacency, weights=weights, initial_positions=positions, initial_yaws=yaws, target=target, **extra
    )


def _field(name: str, parse: Any, spec: dict, *args: Any) -> Any:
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
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"'{name}' must be a number, got {value!r}")
    return float(value)


def _matrix(name: str, value: Any, columns: int | None = None) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"'{name}' must be a list of rows of numbers, got {value!r}") from None
    if array.ndim != 2 or (columns is not None and array.shape[1] not in columns):
        raise ScenarioError(f"'{name}' must be a list of rows of numbers, got shape {array.shape}")
    return array


def _target(spec: dict, side: float | None) -> tuple[np.ndarray, float | None]:
    """Target positions (N, 3) and the default perturbation amplitude (side / 3 for a hexagon)."""
    if "hexagon" in spec:
        side = _number("target.hexagon.side", spec["hexagon"].get("side")) if side is None else side
        if not np.isfinite(side) or side <= 0:
            raise ScenarioError(f"target.hexagon.side (L) must be a positive number of metres, got {side}")
        return hexagon_corners(side), side / 3
    if side is not None:
        raise ScenarioError("a hexagon side (--L) was given but the target is not a hexagon")
    if "polygon" in spec:
        n, side = int(spec["polygon"]["n"]), _number("target.polygon.side", spec["polygon"]["side"])
        if n < 3 or not side > 0:
            raise ScenarioError(f"target.polygon needs n >= 3 and a positive side, got n = {n}, side = {side}")
        xy = polygon(n, side)
    elif "grid" in spec:
        g = spec["grid"]
        rows, cols, spacing = int(g["rows"]), int(g["cols"]), _number("target.grid.spacing", g["spacing"])
        if rows < 2 or cols < 2 or not spacing > 0:
            raise ScenarioError(f"target.grid needs rows, cols >= 2 and a positive spacing, got {g!r}")
        xy = grid(rows, cols, spacing)
    elif "positions" in spec:
        xy = _matrix("target.positions", spec["positions"], columns=(2, 3))[:, :2]
    else:
        raise ScenarioError(
            f"target must hold 'hexagon: {{side}}', 'polygon: {{n, side}}', 'grid: {{rows, cols, spacing}}' "
            f"or 'positions: [[x, y], ...]', got {spec!r}"
        )
    return np.column_stack([xy, np.zeros(len(xy))]), None


def _generated_graph(target_spec: dict, n: int) -> np.ndarray:
    """``graph: generated``: a rigid graph of bounded degree suited to the target."""
    if "grid" in target_spec:
        return triangulated_grid_graph(int(target_spec["grid"]["rows"]), int(target_spec["grid"]["cols"]))
    return henneberg_graph(n)


def _adjacency(spec: dict, n: int) -> np.ndarray:
    if "adjacency" in spec:
        adjacency = _matrix("graph.adjacency", spec["adjacency"])
        if adjacency.shape != (n, n):
            raise ScenarioError(f"graph.adjacency must be {n} x {n} (N = {n}), got shape {adjacency.shape}")
        return adjacency.astype(int)
    if "edges" in spec:
        adjacency = np.zeros((n, n), dtype=int)
        for edge in spec["edges"]:
            if len(edge) != 2 or not all(isinstance(k, int) and 0 <= k < n for k in edge) or edge[0] == edge[1]:
                raise ScenarioError(f"graph.edges entry {edge!r} must be two different agent ids in 0..{n - 1}")
            adjacency[edge[0], edge[1]] = adjacency[edge[1], edge[0]] = 1
        return adjacency
    raise ScenarioError(f"graph must hold 'adjacency' (N x N) or 'edges' ([[i, j], ...]), got {spec!r}")


def _initial(
    spec: dict, target: np.ndarray, amplitude: float | None, seed: int | None
) -> tuple[np.ndarray, np.ndarray]:
    n = len(target)
    yaws = np.array(spec.get("yaws", np.zeros(n)), dtype=float)
    if yaws.shape != (n,):
        raise ScenarioError(f"initial.yaws must hold N = {n} headings (rad), got {spec.get('yaws')!r}")
    if "positions" in spec:
        if seed is not None:
            raise ScenarioError("a seed (--seed) was given but initial positions are given explicitly")
        xy = _matrix("initial.positions", spec["positions"], columns=(2, 3))
        return np.column_stack([xy, np.zeros(len(xy))])[:, :3], yaws
    if "perturbation" in spec:
        p = spec["perturbation"]
        amplitude = _number("initial.perturbation.amplitude_m", p["amplitude_m"]) if "amplitude_m" in p else amplitude
        if amplitude is None:
            raise ScenarioError("initial.perturbation.amplitude_m is required unless the target is a hexagon")
        seed = int(p.get("seed", 1)) if seed is None else seed
        np.random.seed(seed)  # the seed launch file's global-RNG semantics, reproduced exactly
        return target + np.random.uniform(-amplitude, amplitude, (n, 3)), yaws
    raise ScenarioError(f"initial must hold 'positions' or 'perturbation: {{seed: ...}}', got {spec!r}")

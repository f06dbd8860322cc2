"""Scenarios: a team, its graph, its start, and the law it runs, from a YAML file.

A scenario file says which robots (``robot``), how many and where they start
(``target``, ``initial``), who hears whom (``graph``), which guidance class runs at
which rate with which parameters (``guidance``), optionally which controller
(``controller``), and how long the run may take. ``choirbot_examples/scenarios/`` holds
commented examples (``hexagon.yaml``, the seed). Every field is checked here before
anything starts, and errors name the file and the field; the law's own parameters are
checked against its class by the runner (:mod:`choirbot.runner.laws`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from numbers import Integral
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from choirbot.core import graphs
from choirbot.core.frames import POSE_SOURCES
from choirbot.core.parameters import number
from choirbot.core.robots import ROBOTS, WATCHDOG_TIMEOUT_S, RobotModel
from choirbot.core.shapes import grid, hexagon_corners, polygon
from choirbot.core.tasks import TaskSpec, task_spec
from choirbot.errors import ChoirbotError, ScenarioError

#: A guidance's rate when its scenario gives none (the seed's).
DEFAULT_RATE_HZ = 100.0

#: Sim seconds between the edges' draws of a time-varying graph, unless its scenario says:
#: the same at any guidance rate (redrawn every round, 100 times a second, a unicycle's
#: commands flip faster than it can turn, and it jitters in place).
DEFAULT_EDGE_PERIOD_S = 0.1

#: The law of the seed's flagship, and of ``--robots N`` teams.
FORMATION_LAW = "choirbot.guidance:FormationControlGuidance"


@dataclass
class NodeSpec:
    """A node class a scenario names (``module:Class``, or ``file.py:Class`` relative to
    the scenario file) and the parameters it gives it; ``rate_hz`` (Hz) for a guidance."""

    cls: str
    parameters: dict[str, Any] = field(default_factory=dict)
    rate_hz: float = DEFAULT_RATE_HZ


@dataclass
class SafetySpec:
    """``safety:``: each robot's safety filter (:mod:`choirbot.safety`): the distance it
    keeps (m, centre to centre), its barrier gain (see :mod:`choirbot.core.safety`; None:
    the default for what it filters, Robotarium's for velocities, a double integrator's
    for accelerations), and the range of the sensor it sees others with (m)."""

    distance_m: float
    gain: float | None = None
    sensing_radius_m: float = 1.0

    def validate(self, footprint_radius: float) -> None:
        for name in ("distance_m", "gain", "sensing_radius_m"):
            value = getattr(self, name)
            if name == "gain" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
                raise ScenarioError(f"safety.{name} must be a positive number, got {value!r}")
        if self.distance_m < 2 * footprint_radius:
            raise ScenarioError(
                f"safety.distance_m ({self.distance_m:g} m) is less than two footprint radii "
                f"({2 * footprint_radius:g} m): robots that far apart touch"
            )
        if self.sensing_radius_m <= self.distance_m:
            raise ScenarioError(
                f"safety.sensing_radius_m ({self.sensing_radius_m:g} m) must exceed safety.distance_m "
                f"({self.distance_m:g} m): a robot must sense the others before they are too close"
            )


def default_safety(model: RobotModel) -> SafetySpec:
    """The safety filter a scenario gets with ``safety: on`` (or ``--safety on``):
    three footprint radii apart, the barrier's default gain for what it filters, a 1 m
    sensor."""
    return SafetySpec(distance_m=round(3 * model.footprint_radius, 3))


@dataclass
class Scenario:
    """Everything a run needs to know before it starts.

    Arrays have one row per robot; ``adjacency[j, i] = 1`` when j sends to i;
    ``initial_positions`` are (x, y, z) in metres, ``target`` (optional) likewise.
    ``controller`` None: the robot takes the guidance's input itself (integrators).
    ``edge_probability`` below 1 makes the graph time-varying (see
    :func:`choirbot.core.graphs.active_in_neighbors`), its edges drawn again every
    ``edge_period_s`` of sim time; ``leaders``: the agents a law
    treats as leaders (each guidance gets ``is_leader``); ``tolerance_m`` and ``hold_s``
    None: the law's own (its :class:`~choirbot.core.metrics.Convergence`); the names
    of these fields are the scenario file's.
    ``folder``: where the scenario file is, where law modules are looked for first.
    """

    adjacency: np.ndarray
    initial_positions: np.ndarray
    guidance: NodeSpec
    initial_yaws: np.ndarray = field(default=None)  # type: ignore[assignment]
    target: np.ndarray | None = None
    controller: NodeSpec | None = None
    name: str = "scenario"
    robot: str = "turtlebot3_burger"
    simulator_mode: str = ""
    edge_probability: float = 1.0
    edge_seed: int = 0
    edge_period_s: float = DEFAULT_EDGE_PERIOD_S
    leaders: list[int] = field(default_factory=list)
    safety: SafetySpec | None = None
    enable_stamped_cmd_vel: bool = False
    pose_source: str = "odom"
    watchdog_s: float | None = None
    tasks: TaskSpec | None = None
    tolerance_m: float | None = None
    hold_s: float | None = None
    duration_s: float = 120.0
    folder: Path | None = None
    #: A flying team's takeoff height (m), one for all or one per flyer: each starts on
    #: the floor, takes off to it, and lands after the run (1 m by default).
    takeoff_height_m: float | list[float] | None = None
    #: A flying team's robots by name, as Crazyswarm2's ``crazyflies.yaml`` names them
    #: (``cf231``...); None: the model's (``cf0``...). See :attr:`robots`.
    robot_names: list[str] | None = None
    #: What the law computes, when the model takes more than one input (the runner sets
    #: it from the law: :attr:`input`).
    law_input: str | None = None

    def __post_init__(self) -> None:
        if self.initial_yaws is None:
            self.initial_yaws = np.zeros(self.n)
        if self.takeoff_height_m is None and ROBOTS.get(self.robot) is not None and ROBOTS[self.robot].flies:
            self.takeoff_height_m = DEFAULT_TAKEOFF_HEIGHT_M
        if not self.simulator_mode and self.robot in ROBOTS:
            self.simulator_mode = ROBOTS[self.robot].modes[0]
        self.validate()

    @property
    def n(self) -> int:
        return int(self.adjacency.shape[0])

    @property
    def namespaces(self) -> list[str]:
        """Agent i's nodes live in ``agent_i``: the communicator addresses neighbours by
        id. Its robot's topics are in :attr:`robots`."""
        return [f"agent_{i}" for i in range(self.n)]

    @property
    def robots(self) -> list[str]:
        """Robot i's own namespace, where its odometry and commands are: its agent's, or
        its server's name for it (a Crazyflie's ``cf0``)."""
        if self.robot_names is not None:
            return list(self.robot_names)
        pattern = self.model.robot_names
        return [pattern.format(i) for i in range(self.n)] if pattern else self.namespaces

    @property
    def model(self) -> RobotModel:
        return ROBOTS[self.robot]

    @property
    def input(self) -> str:
        """What the guidance computes for this team, and the topic it publishes it on:
        ``velocity`` or ``acceleration``."""
        return self.law_input or self.model.input

    @property
    def filtered_topic(self) -> str:
        """What a safety filter filters: the robot's command, or a flyer's law's input
        (which its controller turns into setpoints)."""
        return self.input if self.model.flies else self.model.command_topic

    @property
    def rate_hz(self) -> float:
        """The guidance rate, which is also the lockstep clock's."""
        return float(self.guidance.rate_hz)

    def neighbors(self, agent_id: int) -> tuple[list[int], list[int]]:
        return graphs.neighbors(self.adjacency, agent_id)

    @property
    def followers(self) -> list[int]:
        """The agents that are not leaders."""
        return [i for i in range(self.n) if i not in self.leaders]

    def parameter(self, name: str) -> np.ndarray:
        """A guidance parameter as an array (e.g. the formation law's ``weights``)."""
        if name not in self.guidance.parameters:
            raise ScenarioError(f"guidance.parameters.{name} is not set (has the law been resolved?)")
        return np.asarray(self.guidance.parameters[name], dtype=float)

    def validate(self) -> None:
        """:raises ScenarioError: naming the inconsistent field and value."""
        graphs.validate_adjacency(self.adjacency)
        n = self.n
        if n < 2:
            raise ScenarioError(f"a team needs at least 2 robots, got N = {n}")
        if not isinstance(self.name, str) or not re.fullmatch(r"[\w.-]+", self.name):
            raise ScenarioError(f"name must be letters, digits, '_', '-' or '.' (a folder name), got {self.name!r}")
        for name in ("initial_positions", "target"):
            value = getattr(self, name)
            if value is not None and value.shape[0] != n:
                raise ScenarioError(f"{FILE_NAMES[name]} has {value.shape[0]} rows but N = {n}")
        for name in ("initial_positions", "initial_yaws", "target"):
            value = getattr(self, name)
            if value is not None and not np.all(np.isfinite(value)):
                raise ScenarioError(f"{FILE_NAMES[name]} must hold finite numbers, got {value.tolist()}")
        if not isinstance(self.robot, str) or self.robot not in ROBOTS:
            raise ScenarioError(f"robot must be one of {sorted(ROBOTS)}, got {self.robot!r}")
        model = self.model
        if self.simulator_mode not in model.modes:
            raise ScenarioError(
                f"simulator_mode must be one of {list(model.modes)} for {self.robot}, got {self.simulator_mode!r}"
            )
        self._validate_flight(model)
        radius = model.footprint_radius
        xy = self.initial_positions[:, :2]
        for i in range(n):
            for j in range(i + 1, n):
                gap = float(np.linalg.norm(xy[i] - xy[j]))
                if gap < 2 * radius:
                    raise ScenarioError(
                        f"initial.positions of {self.namespaces[i]} and {self.namespaces[j]} are {gap:.3f} m apart: "
                        f"robots would overlap (less than two footprint radii of {self.robot}, {2 * radius:g} m)"
                    )
        if self.controller is None and model.needs_controller:
            raise ScenarioError(f"a {self.robot} needs a controller (it takes {model.command_topic})")
        if self.controller is not None and not model.needs_controller:
            raise ScenarioError(f"a {self.robot} takes the guidance's {model.input} itself: give it no controller")
        if not 0 < self.edge_probability <= 1:
            raise ScenarioError(f"graph.time_varying.p must be in (0, 1], got {self.edge_probability}")
        if not (np.isfinite(self.edge_period_s) and self.edge_period_s > 0):
            raise ScenarioError(f"graph.time_varying.period_s must be positive, got {self.edge_period_s}")
        self._validate_leaders()
        if self.safety is not None:
            self.safety.validate(radius)
        if self.tasks is not None:
            self.tasks.validate(n)
        if not isinstance(self.enable_stamped_cmd_vel, bool):
            raise ScenarioError(f"enable_stamped_cmd_vel must be true or false, got {self.enable_stamped_cmd_vel!r}")
        if self.enable_stamped_cmd_vel and not model.unicycle:
            raise ScenarioError(f"enable_stamped_cmd_vel is for robots that take cmd_vel; a {self.robot} takes "
                                f"{model.command_topic}")  # fmt: skip
        if self.pose_source not in POSE_SOURCES:
            raise ScenarioError(f"pose_source must be one of {list(POSE_SOURCES)}, got {self.pose_source!r}")
        if self.watchdog_s is not None and model.input == "acceleration":
            raise ScenarioError(f"watchdog: a {self.robot} cannot be stopped by a zero command")
        if self.watchdog_s is not None and not (np.isfinite(self.watchdog_s) and self.watchdog_s > 0):
            raise ScenarioError(f"watchdog.timeout_s must be positive, got {self.watchdog_s}")
        for name in TIMES:
            value = getattr(self, name)
            if value is not None and (not np.isfinite(value) or value <= 0):
                raise ScenarioError(f"{name} must be positive, got {value}")
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0:
            raise ScenarioError(f"guidance.rate_hz must be positive, got {self.rate_hz}")

    def _validate_flight(self, model: RobotModel) -> None:
        """A flyer's takeoff height; a ground robot's target in the plane."""
        if not model.flies:
            if self.takeoff_height_m is not None:
                raise ScenarioError(f"takeoff_height_m is for robots that fly; a {self.robot} does not")
            if self.robot_names is not None:
                raise ScenarioError(f"robot_names is for flyers, named by their server; a {self.robot} lives in its "
                                    "agent's namespace (agent_i)")  # fmt: skip
            if self.target is not None and np.any(self.target[:, 2] != 0):
                raise ScenarioError(f"target.positions: a {self.robot} moves in the plane, so their z must be 0")
            return
        if self.pose_source == "ground_truth":
            raise ScenarioError(
                "pose_source ground_truth: not yet for a flying team (docs/quadrotors.md); leave it out"
            )
        if np.any(self.initial_positions[:, 2] != 0):
            raise ScenarioError("initial.positions: flyers start on the floor, so their z must be 0 (they take off to "
                                "takeoff_height_m)")  # fmt: skip
        names = self.robot_names
        if names is not None and not (
            isinstance(names, list) and len(names) == self.n and len(set(names)) == self.n
            and all(isinstance(name, str) and re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) for name in names)
        ):  # fmt: skip
            raise ScenarioError(f"robot_names must name each of the N = {self.n} flyers once, each a ROS name "
                                f"(a letter, then letters, digits or '_'), got {names!r}")  # fmt: skip
        taken = [name for name in names or () if name == "all" or re.fullmatch(r"agent_\d+", name)]
        if taken:
            raise ScenarioError(f"robot_names: {taken} are taken ('all' is the team's services, agent_i an agent's "
                                "namespace): name the flyers otherwise")  # fmt: skip
        h = np.atleast_1d(np.asarray(self.takeoff_height_m, dtype=float))
        if h.ndim != 1 or len(h) not in (1, self.n) or not np.all(np.isfinite(h) & (h > 0)):
            raise ScenarioError(f"takeoff_height_m must be a positive height (m), or one per flyer (N = {self.n}), "
                                f"got {self.takeoff_height_m!r}")  # fmt: skip

    @property
    def takeoff_heights(self) -> np.ndarray:
        """Each flyer's takeoff height (N,), m."""
        return np.broadcast_to(np.asarray(self.takeoff_height_m, dtype=float), (self.n,)).copy()

    def _validate_leaders(self) -> None:
        leaders = self.leaders
        ids = isinstance(leaders, list) and all(isinstance(k, Integral) and not isinstance(k, bool) for k in leaders)
        if not ids:
            raise ScenarioError(f"leaders must be a list of agent ids, got {leaders!r}")
        self.leaders = [int(k) for k in leaders]
        outside = [k for k in leaders if not 0 <= k < self.n]
        if outside:
            raise ScenarioError(f"leaders holds {outside}, not agent ids (0..{self.n - 1})")
        if len(set(leaders)) != len(leaders):
            raise ScenarioError(f"leaders lists an agent twice: {leaders}")
        if len(leaders) == self.n:
            raise ScenarioError(f"leaders lists every agent ({leaders}): a team needs a follower")


#: Fields of :class:`Scenario` by their names in a scenario file, where they differ.
FILE_NAMES = {"initial_positions": "initial.positions", "initial_yaws": "initial.yaws", "target": "target"}

#: The run's tolerance and times, by their names in a scenario file and in :class:`Scenario`.
TIMES = ("tolerance_m", "hold_s", "duration_s")
#: A flying team's takeoff height unless its scenario says (m).
DEFAULT_TAKEOFF_HEIGHT_M = 1.0

SIMULATOR_MODES = tuple(sorted({mode for model in ROBOTS.values() for mode in model.modes}))


def seed_hexagon(side: float = 3.0, seed: int = 1) -> Scenario:
    """The seed's flagship: six robots, hexagon sides and long diagonals as edges.

    Start positions are the corners perturbed by ``np.random.seed(seed);
    np.random.uniform(-L/3, L/3, (6, 3))``, as in the seed's launch file (z included,
    though a ground robot ignores it). The desired distances are the seed's matrix.
    """
    if not np.isfinite(side) or side <= 0:
        raise ScenarioError(f"L (hexagon side) must be a positive number of metres, got {side}")
    adjacency = np.array([[(i + j) % 2 for j in range(6)] for i in range(6)])
    L = side
    weights = [
        [0, L, 0, 2 * L, 0, L],
        [L, 0, L, 0, 2 * L, 0],
        [0, L, 0, L, 0, 2 * L],
        [2 * L, 0, L, 0, L, 0],
        [0, 2 * L, 0, L, 0, L],
        [L, 0, 2 * L, 0, L, 0],
    ]
    corners = hexagon_corners(side)
    start = corners + np.random.RandomState(seed).uniform(-side / 3, side / 3, (6, 3))  # the launch file's draw
    guidance = NodeSpec(FORMATION_LAW, {"gain": 0.1, "weights": [[float(w) for w in row] for row in weights]})
    return Scenario(
        adjacency=adjacency, initial_positions=start, target=corners, guidance=guidance, name="hexagon",
        controller=NodeSpec(ROBOTS["turtlebot3_burger"].default_controller),
    )  # fmt: skip


#: Teams of more robots than this run in the kinematic world, at a lower guidance rate
#: (measured: ``scripts/bench_formation.py``).
LARGE_TEAM = 24


def team_scenario(n: int, *, spacing: float = 2.0, seed: int = 1) -> Scenario:
    """A generated N-robot formation: a grid target as square as N allows (a regular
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
            "guidance": {"class": FORMATION_LAW, "rate_hz": 10.0 if large else 100.0, "parameters": {"gain": 0.1}},
            "simulator_mode": "kinematic" if large else "dynamic",
            "duration_s": 120.0,
        }
    )


def save_scenario(scenario: Scenario, path: Path) -> Path:
    """Write a scenario with every value explicit (positions, matrices, the law's
    parameters as given), so that :func:`load_scenario` reads back the same scenario."""
    doc: dict[str, Any] = {"name": scenario.name, "robot": scenario.robot, "simulator_mode": scenario.simulator_mode}
    if scenario.target is not None:
        doc["target"] = {"positions": scenario.target[:, : scenario.model.dims].tolist()}
    doc["graph"] = {"adjacency": scenario.adjacency.astype(int).tolist()}
    if scenario.edge_probability < 1:
        doc["graph"]["time_varying"] = {"p": scenario.edge_probability, "seed": scenario.edge_seed,
                                        "period_s": scenario.edge_period_s}  # fmt: skip
    if scenario.leaders:
        doc["leaders"] = list(scenario.leaders)
    if scenario.safety is not None:
        doc["safety"] = dict(vars(scenario.safety))
    if scenario.enable_stamped_cmd_vel:
        doc["enable_stamped_cmd_vel"] = True
    if scenario.pose_source != "odom":
        doc["pose_source"] = scenario.pose_source
    if scenario.watchdog_s is not None:
        doc["watchdog"] = {"timeout_s": scenario.watchdog_s}
    if scenario.tasks is not None:
        doc["tasks"] = scenario.tasks.as_dict()
    doc["initial"] = {"positions": scenario.initial_positions.tolist(), "yaws": scenario.initial_yaws.tolist()}
    g = scenario.guidance
    doc["guidance"] = {"class": g.cls, "rate_hz": g.rate_hz, "parameters": g.parameters}
    c = scenario.controller
    doc["controller"] = "none" if c is None else {"class": c.cls, "parameters": c.parameters}
    doc.update({key: getattr(scenario, key) for key in TIMES if getattr(scenario, key) is not None})
    if scenario.takeoff_height_m is not None:
        doc["takeoff_height_m"] = scenario.takeoff_height_m
    if scenario.robot_names is not None:
        doc["robot_names"] = list(scenario.robot_names)
    path.write_text(plain_yaml(doc))
    return path


class _PlainDumper(yaml.SafeDumper):
    """No anchors and aliases: rcl's parameter-file parser refuses them."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def plain_yaml(doc: Any) -> str:
    """YAML for a file ROS 2 or a person reads: key order kept, short lists inline, no aliases."""
    return yaml.dump(doc, Dumper=_PlainDumper, sort_keys=False, default_flow_style=None)


#: libyaml's loader where PyYAML has it: a scenario of 1,000 robots takes seconds in pure Python.
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def read_yaml(path: Path, what: str, error: type[ChoirbotError] = ScenarioError) -> Any:
    """A YAML file's document; a file that cannot be read or parsed raises ``error``,
    naming it as a ``what`` (a scenario, a sweep)."""
    try:
        with open(path) as stream:  # YAML's errors name the file
            return yaml.load(stream, Loader=_LOADER)
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from None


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


FIELDS = {"name", "robot", "simulator_mode", "enable_stamped_cmd_vel", "pose_source", "watchdog", "N", "target",
          "graph", "leaders", "safety", "initial", "guidance", "controller", "tolerance_m", "hold_s",
          "duration_s", "tasks", "takeoff_height_m", "robot_names"}  # fmt: skip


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
    robot = doc.get("robot", "turtlebot3_burger")
    if not isinstance(robot, str):
        raise ScenarioError(f"robot must be one of {sorted(ROBOTS)}, got {robot!r}")
    fields = ("name", "robot", "simulator_mode", "enable_stamped_cmd_vel", "pose_source", "leaders", "robot_names")
    extra: dict[str, Any] = {k: doc[k] for k in fields if k in doc}
    extra.update({key: _number(key, doc[key]) for key in TIMES if key in doc})
    if "takeoff_height_m" in doc:
        h = doc["takeoff_height_m"]
        extra["takeoff_height_m"] = (
            [_number("takeoff_height_m", v) for v in h] if isinstance(h, list) else _number("takeoff_height_m", h)
        )
    return Scenario(
        adjacency=adjacency,
        initial_positions=positions,
        initial_yaws=yaws,
        target=target,
        guidance=_field("guidance", _guidance, _get(doc, "guidance", dict)),
        controller=_controller(doc.get("controller"), robot),
        edge_probability=probability,
        edge_seed=edge_seed,
        edge_period_s=edge_period,
        safety=_safety(doc.get("safety", "off"), robot),
        watchdog_s=_watchdog(doc.get("watchdog", "off"), ROBOTS.get(robot)),
        tasks=_field("tasks", task_spec, doc.get("tasks")),
        folder=folder,
        **extra,
    )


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


def _safety(spec: Any, robot: str) -> SafetySpec | None:
    """``safety``: ``off`` (the default), ``on`` (:func:`default_safety`), or a mapping
    of :class:`SafetySpec`'s fields (the others default as with ``on``)."""
    if spec in ("off", False):
        return None
    if robot not in ROBOTS:
        raise ScenarioError(f"robot must be one of {sorted(ROBOTS)}, got {robot!r}")
    if spec in ("on", True):
        return default_safety(ROBOTS[robot])
    _keys("safety", spec, {"distance_m", "gain", "sensing_radius_m"})
    return SafetySpec(**{**vars(default_safety(ROBOTS[robot])), **spec})


def _watchdog(spec: Any, model: RobotModel | None) -> float | None:
    """``watchdog``: ``off`` (the default), ``on`` (the robot's default timeout), or
    ``{timeout_s: T}``; the timeout in wall seconds (see :mod:`choirbot.safety.watchdog`)."""
    if spec in ("off", False):
        return None
    default = model.watchdog_timeout_s if model is not None else WATCHDOG_TIMEOUT_S
    if spec in ("on", True):
        return default
    _keys("watchdog", spec, {"timeout_s"})
    return _number("watchdog.timeout_s", spec.get("timeout_s", default))


def _guidance(spec: dict) -> NodeSpec:
    unknown = sorted(set(spec) - {"class", "rate_hz", "parameters"})
    if unknown:
        raise ScenarioError(f"guidance: unknown field(s) {unknown}; expected class, rate_hz, parameters")
    node = _node_spec("guidance", spec)
    node.rate_hz = _number("guidance.rate_hz", spec.get("rate_hz", DEFAULT_RATE_HZ))
    return node


def _controller(spec: Any, robot: str) -> NodeSpec | None:
    """``controller``: a class and parameters, ``none``, or absent (the robot's default)."""
    if spec == "none":
        return None
    if spec is None:
        default = ROBOTS[robot].default_controller if robot in ROBOTS else None
        return None if default is None else NodeSpec(default)
    if not isinstance(spec, dict):
        raise ScenarioError(f"controller must be a mapping (class, parameters) or 'none', got {spec!r}")
    unknown = sorted(set(spec) - {"class", "parameters"})
    if unknown:
        raise ScenarioError(f"controller: unknown field(s) {unknown}; expected class, parameters")
    return _node_spec("controller", spec)


def _node_spec(section: str, spec: dict) -> NodeSpec:
    cls = spec.get("class")
    if not isinstance(cls, str) or cls.count(":") != 1 or not all(cls.split(":")):
        raise ScenarioError(f"{section}.class must be 'module:Class' (or 'file.py:Class'), got {cls!r}")
    parameters = spec.get("parameters", {}) or {}
    if not isinstance(parameters, dict):
        raise ScenarioError(f"{section}.parameters must be a mapping of names to values, got {parameters!r}")
    return NodeSpec(cls, dict(parameters))

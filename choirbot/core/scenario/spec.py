"""What a run needs to know before it starts: :class:`Scenario`, the node classes it
names (:class:`NodeSpec`) and its safety filter (:class:`SafetySpec`), each checked as
it is built.

A scenario checks itself whatever made it: a scenario file (:mod:`choirbot.core.scenario.parse`),
a preset (:mod:`choirbot.core.scenario.presets`), a sweep's variation or a test; its
errors name the scenario file's fields. The rest of the toolbox imports it from
:mod:`choirbot.core.scenario`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, fields
from numbers import Integral
from pathlib import Path
from typing import Any

import numpy as np

from choirbot.core import graphs
from choirbot.core.frames import POSE_SOURCES
from choirbot.core.groups import agent_groups
from choirbot.core.naming import agent_namespace
from choirbot.core.proximity import close_pairs
from choirbot.core.robots import RobotModel, robot_model
from choirbot.core.scenario.fields import TIMES
from choirbot.core.tasks import TaskSpec
from choirbot.errors import ScenarioError

#: A guidance's rate when its scenario gives none (the seed's).
DEFAULT_RATE_HZ = 100.0

#: Sim seconds between the edges' draws of a time-varying graph, unless its scenario says:
#: the same at any guidance rate (redrawn every round, 100 times a second, a unicycle's
#: commands flip faster than it can turn, and it jitters in place).
DEFAULT_EDGE_PERIOD_S = 0.1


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
        for name in SAFETY_FIELDS:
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


#: ``safety:``'s fields, :class:`SafetySpec`'s.
SAFETY_FIELDS = tuple(f.name for f in fields(SafetySpec))


def default_safety(model: RobotModel) -> SafetySpec:
    """The safety filter a scenario gets with ``safety: on`` (or ``--safety on``):
    three footprint radii apart, the barrier's default gain for what it filters, a 1 m
    sensor."""
    return SafetySpec(distance_m=round(3 * model.footprint_radius, 3))


#: Fields of :class:`Scenario` by their names in a scenario file, where they differ.
FILE_NAMES = {"initial_positions": "initial.positions", "initial_yaws": "initial.yaws", "target": "target"}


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
    #: The ``groups`` layout's processes: a number of groups, or the groups as lists of
    #: agent ids (:func:`choirbot.core.groups.agent_groups`); None: the runner's choice.
    groups: int | list[list[int]] | None = None
    #: In a large team's groups, the robots (agent ids) whose odometry and commands are
    #: also on their own topics (``/agent_i/odom``, ``cmd_vel``), besides their group's;
    #: None: every robot's in a team of up to ``LARGE_TEAM``, none in a larger one
    #: (:attr:`choirbot.runner.plan.Plan.exposed`).
    expose: list[int] | None = None
    #: What the law computes, when the model takes more than one input (the runner sets
    #: it from the law: :attr:`input`).
    law_input: str | None = None
    _edge_ends: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = field(default=None, init=False, repr=False,
                                                                               compare=False)  # fmt: skip

    def __post_init__(self) -> None:
        if self.initial_yaws is None:
            self.initial_yaws = np.zeros(self.n)
        model, self.robot = robot_model(self.robot, self.folder)
        if self.takeoff_height_m is None:
            self.takeoff_height_m = model.takeoff_height_m
        if not self.simulator_mode:
            self.simulator_mode = model.modes[0]
        self.validate()

    @property
    def n(self) -> int:
        return int(self.adjacency.shape[0])

    @property
    def namespaces(self) -> list[str]:
        """Agent i's nodes live in ``agent_i``: the communicator addresses neighbours by
        id. Its robot's topics are in :attr:`robots`."""
        return [agent_namespace(i) for i in range(self.n)]

    @property
    def robots(self) -> list[str]:
        """Robot i's own namespace, where its odometry and commands are: its agent's, or
        its server's name for it (a Crazyflie's ``cf0``)."""
        if self.robot_names is not None:
            return list(self.robot_names)
        pattern = self.model.robot_names
        return [pattern.format(i) for i in range(self.n)] if pattern else self.namespaces

    def robot_name(self, i: int) -> str:
        """Robot i's, as :attr:`robots` (a look per agent at a list of a large team's N was N squared)."""
        if self.robot_names is not None:
            return self.robot_names[i]
        pattern = self.model.robot_names
        return pattern.format(i) if pattern else agent_namespace(i)

    @property
    def model(self) -> RobotModel:
        """The robot model ``robot`` names (:func:`choirbot.core.robots.robot_model`)."""
        return robot_model(self.robot, self.folder)[0]

    @property
    def input(self) -> str:
        """What the guidance computes for this team, and the topic it publishes it on:
        ``velocity`` or ``acceleration``."""
        return self.law_input or self.model.input

    @property
    def rate_hz(self) -> float:
        """The guidance rate, which is also the lockstep clock's."""
        return float(self.guidance.rate_hz)

    @property
    def edge_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """The graph's undirected edges (i < j), their ends as two arrays
        (:func:`choirbot.core.graphs.edge_ends`), worked out once for an adjacency: a
        law's metric takes them at every sample, and a thousand robots' matrix is a
        million entries to look through."""
        if self._edge_ends is None or self._edge_ends[0] is not self.adjacency:
            self._edge_ends = (self.adjacency, graphs.edge_ends(self.adjacency))
        return self._edge_ends[1]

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
        model = self.model
        if self.simulator_mode not in model.modes:
            raise ScenarioError(
                f"simulator_mode must be one of {list(model.modes)} for {self.robot}, got {self.simulator_mode!r}"
            )
        model.refuse(self)
        radius = model.footprint_radius
        xy = self.initial_positions[:, :2]
        close = close_pairs(xy, 2 * radius)  # the first pair (by ids) nearer than two radii
        if len(close):
            i, j = (int(v) for v in close[0])
            gap = float(np.linalg.norm(xy[i] - xy[j]))
            raise ScenarioError(
                f"initial.positions of {agent_namespace(i)} and {agent_namespace(j)} are {gap:.3f} m apart: "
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
        if self.expose is not None:
            self.expose = self._agent_ids("expose")
        if self.groups is not None:
            agent_groups(self.n, self.groups)
        if self.safety is not None:
            self.safety.validate(radius)
        if self.tasks is not None:
            self.tasks.validate(n)
        if not isinstance(self.enable_stamped_cmd_vel, bool):
            raise ScenarioError(f"enable_stamped_cmd_vel must be true or false, got {self.enable_stamped_cmd_vel!r}")
        if self.enable_stamped_cmd_vel and not model.stampable:
            raise ScenarioError(f"enable_stamped_cmd_vel is for robots that take cmd_vel; a {self.robot} takes "
                                f"{model.command_topic}")  # fmt: skip
        if self.pose_source not in POSE_SOURCES:
            raise ScenarioError(f"pose_source must be one of {list(POSE_SOURCES)}, got {self.pose_source!r}")
        if self.watchdog_s is not None and model.watchdog is None:
            raise ScenarioError(f"watchdog: a {self.robot} cannot be stopped by a zero command")
        if self.watchdog_s is not None and not (np.isfinite(self.watchdog_s) and self.watchdog_s > 0):
            raise ScenarioError(f"watchdog.timeout_s must be positive, got {self.watchdog_s}")
        for name in TIMES:
            value = getattr(self, name)
            if value is not None and (not np.isfinite(value) or value <= 0):
                raise ScenarioError(f"{name} must be positive, got {value}")
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0:
            raise ScenarioError(f"guidance.rate_hz must be positive, got {self.rate_hz}")

    @property
    def takeoff_heights(self) -> np.ndarray:
        """Each flyer's takeoff height (N,), m."""
        return np.broadcast_to(np.asarray(self.takeoff_height_m, dtype=float), (self.n,)).copy()

    def _agent_ids(self, name: str) -> list[int]:
        """Field ``name``, a list of agent ids, each once, as ints.

        :raises ScenarioError: for anything else, naming the field."""
        value = getattr(self, name)
        ids = isinstance(value, list) and all(isinstance(k, Integral) and not isinstance(k, bool) for k in value)
        if not ids:
            raise ScenarioError(f"{name} must be a list of agent ids, got {value!r}")
        outside = [k for k in value if not 0 <= k < self.n]
        if outside:
            raise ScenarioError(f"{name} holds {outside}, not agent ids (0..{self.n - 1}): no such robot")
        if len(set(value)) != len(value):
            raise ScenarioError(f"{name} lists an agent twice: {value}")
        return [int(k) for k in value]

    def _validate_leaders(self) -> None:
        self.leaders = self._agent_ids("leaders")
        if len(self.leaders) == self.n:
            raise ScenarioError(f"leaders lists every agent ({self.leaders}): a team needs a follower")

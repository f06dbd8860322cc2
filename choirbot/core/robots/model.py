"""What a robot model is: one object that knows its robot.

A model carries its facts (what a law computes for it, what it takes and on which
topic, its limits and size) and names the parts of the toolbox's other layers that
serve it, each as a ``module:Name`` reference (or the object itself, in a user's
file): the codec of its command on the wire (:mod:`choirbot.ros.commands`), the
worlds that simulate it by the simulator's ``mode`` and what the simulator offers each
of its robots (:mod:`sim_bridge`), its controller, its safety filter's map
(:mod:`choirbot.core.safety_maps`) and its watchdog.
Everything model-specific is asked of the model; nothing branches on which one it is.
Every model has the same contract on the wire: ``nav_msgs/Odometry`` on ``odom`` out,
one command topic in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from choirbot.core.unicycle import UnicycleLimits
from choirbot.errors import ScenarioError

#: A :class:`choirbot.core.scenario.Scenario`, which knows its model (and so imports this).
Scenario = Any

#: With a safety filter (:mod:`choirbot.safety`) the node that commands a robot publishes
#: its command on the command topic plus this (``cmd_vel_des``, ``velocity_des``...),
#: and the filter publishes the command itself.
NOMINAL_SUFFIX = "_des"
#: With a watchdog on the robot (:mod:`choirbot.safety.watchdog`) the agent's last node
#: publishes the command on the command topic plus this (``cmd_vel_agent``...), and the
#: watchdog passes it on to the command topic.
WATCHED_SUFFIX = "_agent"
#: Wall seconds without a command after which a watchdog stops its robot: 25 control
#: periods at 100 Hz, 5 at 20 Hz; checked every fifth of it, a robot whose agent dies
#: is commanded zero within 0.3 s.
WATCHDOG_TIMEOUT_S = 0.25
#: Worlds that move their robots exactly as commanded, at any step: a physics rate of
#: one step per clock tick will do (:attr:`RobotModel.physics_hz` is a physical world's).
EXACT_MODES = ("kinematic", "integrator")

#: A part of another layer a model names: ``"module:Name"``, or the object itself.
Reference = Any


@dataclass(frozen=True)
class RobotModel:
    """One kind of robot, in the plane unless it says otherwise (:mod:`.flyer`).

    ``input``: what a guidance computes for it, and the topic it publishes that on:
    ``velocity`` (m/s, world frame) or ``acceleration`` (m/s^2, world frame).
    ``command_topic``: what the robot itself takes, in the message its ``codec``
    reads and writes; a robot whose command is not its law's input needs a controller
    (``default_controller``) to turn one into the other.
    """

    name: str
    input: str
    command_topic: str
    max_speed: float  # m/s
    footprint_radius: float  # m: two robots closer than twice this overlap
    #: The simulator's worlds for it by ``mode``, the default first: each a factory
    #: ``(physics_dt_sec, model) -> World`` (:class:`sim_bridge.world.World`).
    worlds: dict[str, Reference]
    #: Its command on the wire (:class:`choirbot.ros.commands.Codec`), made from the model.
    codec: Reference = "choirbot.ros.commands:Vector3Codec"
    #: What the simulator offers each of its robots (:class:`sim_bridge.ports.RobotPort`).
    port: Reference = "sim_bridge.ports:CommandPort"
    #: What its safety filter keeps safe (:mod:`choirbot.core.safety_maps`), made
    #: from the model and the order of what it filters (1: velocities, 2: accelerations).
    safety: Reference = "choirbot.core.safety_maps:IntegratorSafety"
    #: The node that stops it when its commands stop (:mod:`choirbot.safety.watchdog`);
    #: None: nothing a watchdog could send stops it (a zero acceleration does not).
    watchdog: Reference | None = "choirbot.safety.watchdog:CommandWatchdog"
    max_angular: float | None = None  # rad/s (unicycles)
    max_acceleration: float | None = None  # m/s^2 (double integrators)
    default_controller: str | None = None  # "module:Class", for robots that need one
    wheels: UnicycleLimits | None = None  # a differential-drive robot's wheels and limits
    urdf: str | None = None  # its body in the pybullet world: a file of sim_bridge/urdf
    dims: int = 2  # it moves in the plane (2) or in space (3)
    other_inputs: tuple[str, ...] = ()  # what else a guidance may compute for it (through its controller)
    physics_hz: float | None = None  # the least physics rate its physical world needs (None: a step per clock tick)
    #: Its robots' own names, by agent id, when a server of its own names them apart from
    #: the agents (Crazyswarm2's ``cf0``...: ``/cf0/cmd_full_state``, ``/cf0/odom``);
    #: None: robot i lives in its agent's namespace, ``agent_i``, as a TurtleBot3 does.
    robot_names: str | None = None
    #: Services on the robot its watchdog (:mod:`choirbot.safety.watchdog`) calls to stop
    #: it, when a zero command would not (a Crazyflie lands); in the robot's namespace.
    stop_services: tuple[str, ...] = ()
    #: Wall seconds without a command after which its watchdog stops it.
    watchdog_timeout_s: float = WATCHDOG_TIMEOUT_S
    #: Its velocity may point anywhere (an integrator's); else only along its heading
    #: (a unicycle's: it is commanded forward speed and turn rate).
    holonomic: bool = True
    #: Its command may come as ``TwistStamped`` (``enable_stamped_cmd_vel``, as a Jazzy
    #: TurtleBot3 chooses); the real robot's does (a rehearsal's).
    stampable: bool = False
    #: Its safety filter sits between its law and its controller, on the law's input
    #: (a flyer's setpoints are no command to filter), not on the robot's command.
    filters_input: bool = False
    #: The simulator's parameters that make it behave as the real robot does, in a
    #: rehearsal (:func:`choirbot.runner.parameters.rehearsal_simulator`).
    rehearsal: dict[str, Any] = field(default_factory=dict)
    #: A rehearsal keeps its scenario's guidance rate (a flyer's setpoints), instead of
    #: a real deployment's (:data:`choirbot.runner.plan.REHEARSAL_RATE_HZ`).
    rehearsal_keeps_rate: bool = False
    #: The height it takes off to as its run starts, and lands from after it (m); None:
    #: it does not fly (:mod:`.flyer`).
    takeoff_height_m: float | None = None

    @property
    def modes(self) -> tuple[str, ...]:
        """The simulator's worlds for it, the default first."""
        return tuple(self.worlds)

    @property
    def inputs(self) -> tuple[str, ...]:
        """What a guidance may compute for it: ``input`` first."""
        return (self.input, *self.other_inputs)

    @property
    def needs_controller(self) -> bool:
        return self.command_topic != self.input

    @property
    def lands(self) -> bool:
        """It takes off as its run starts and lands after it."""
        return self.takeoff_height_m is not None

    def filtered_topic(self, law_input: str) -> str:
        """What its safety filter filters, for a law that computes ``law_input``."""
        return law_input if self.filters_input else self.command_topic

    def least_physics_hz(self, mode: str) -> float | None:
        """The least physics rate (Hz) its world ``mode`` needs (None: a step per clock
        tick will do: a world that moves it exactly, or one that asks for no more)."""
        return None if mode in EXACT_MODES else self.physics_hz

    def physics_rate(self, mode: str, clock_hz: float) -> float:
        """The physics rate (Hz) to run its world ``mode`` at, at a clock of ``clock_hz``."""
        return self.least_physics_hz(mode) or clock_hz

    def simulator_parameters(self, scenario: Scenario, clock_hz: float) -> dict[str, Any]:
        """The simulator's parameters it needs besides everyone's (:mod:`sim_bridge.simulator`)."""
        return {}

    def refuse(self, scenario: Scenario) -> None:
        """What it cannot do in ``scenario``: a robot in the plane neither flies nor has
        a name of its own, and its target is on the floor.

        :raises ScenarioError: naming the field.
        """
        if scenario.takeoff_height_m is not None:
            raise ScenarioError(f"takeoff_height_m is for robots that fly; a {self.name} does not")
        if scenario.robot_names is not None:
            raise ScenarioError(f"robot_names is for flyers, named by their server; a {self.name} lives in its "
                                "agent's namespace (agent_i)")  # fmt: skip
        if scenario.target is not None and np.any(scenario.target[:, 2] != 0):
            raise ScenarioError(f"target.positions: a {self.name} moves in the plane, so their z must be 0")

    def check(self) -> None:
        """That it is a model the toolbox can use: its own fields consistent.

        :raises ScenarioError: naming the field.
        """
        where = f"robot model {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise ScenarioError(f"a robot model's name must be a non-empty string, got {self.name!r}")
        if self.input not in ("velocity", "acceleration"):
            raise ScenarioError(f"{where}: input must be 'velocity' or 'acceleration', got {self.input!r}")
        if self.dims not in (2, 3):
            raise ScenarioError(f"{where}: dims must be 2 or 3, got {self.dims!r}")
        for name in ("max_speed", "footprint_radius", "watchdog_timeout_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ScenarioError(f"{where}: {name} must be a positive number, got {value!r}")
        if self.input == "acceleration" and not (self.max_acceleration or 0) > 0:
            raise ScenarioError(f"{where}: a robot commanded accelerations needs a positive max_acceleration")
        if not (isinstance(self.worlds, dict) and self.worlds):
            raise ScenarioError(f"{where}: worlds must map at least one simulator mode to its world")
        if not isinstance(self.command_topic, str) or not self.command_topic.isidentifier():
            raise ScenarioError(f"{where}: command_topic must be a topic name, got {self.command_topic!r}")

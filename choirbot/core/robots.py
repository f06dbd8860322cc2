"""Robot models: what each kind of robot takes as its command, and its limits.

A scenario names its model (``robot:``); the simulator, the runner and the plots take
everything model-specific from here. Every model has the same contract on the wire:
``nav_msgs/Odometry`` on ``odom`` out, one command topic in.
"""

from __future__ import annotations

from dataclasses import dataclass

from choirbot.core.unicycle import (
    BURGER,
    BURGER_FIRMWARE,
    BURGER_FOOTPRINT_RADIUS_M,
    TURTLEBOT3_COMMAND_STEP,
    UnicycleLimits,
)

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


#: Crazyswarm2's default rate of a flyer's ``pose`` (its firmware's logging), Hz.
CRAZYSWARM_POSE_RATE_HZ = 10.0
#: Worlds that move their robots exactly as commanded, at any step: a physics rate of
#: one step per clock tick will do (:attr:`RobotModel.physics_hz` is a physical world's).
EXACT_MODES = ("kinematic", "integrator")


@dataclass(frozen=True)
class RobotModel:
    """One kind of robot.

    ``input``: what a guidance computes for it, and the topic it publishes that on:
    ``velocity`` (m/s, world frame) or ``acceleration`` (m/s^2, world frame).
    ``command_topic``: what the robot itself takes: ``cmd_vel`` (geometry_msgs/Twist, or
    TwistStamped with ``enable_stamped_cmd_vel``: a controller turns the guidance's
    velocity into it) or the guidance's own topic
    (geometry_msgs/Vector3: no controller, as ChoiRbot's integrators).
    """

    name: str
    input: str
    command_topic: str
    max_speed: float  # m/s
    footprint_radius: float  # m: two robots closer than twice this overlap
    modes: tuple[str, ...]  # the simulator's worlds for it, the default first
    max_angular: float | None = None  # rad/s (unicycles)
    max_acceleration: float | None = None  # m/s^2 (double integrators)
    default_controller: str | None = None  # "module:Class", for robots that need one
    wheels: UnicycleLimits | None = None  # a differential-drive robot's wheels and limits
    urdf: str | None = None  # its body in the pybullet world: a file of sim_bridge/urdf
    dims: int = 2  # it moves in the plane (2) or flies (3)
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

    @property
    def unicycle(self) -> bool:
        return self.command_topic == "cmd_vel"

    @property
    def inputs(self) -> tuple[str, ...]:
        """What a guidance may compute for it: ``input`` first."""
        return (self.input, *self.other_inputs)

    @property
    def flies(self) -> bool:
        return self.dims == 3

    @property
    def needs_controller(self) -> bool:
        return self.command_topic != self.input


ROBOTS = {
    model.name: model
    for model in (
        RobotModel(
            "turtlebot3_burger",
            input="velocity",
            command_topic="cmd_vel",
            max_speed=BURGER.max_linear,
            max_angular=BURGER.max_angular,
            footprint_radius=BURGER_FOOTPRINT_RADIUS_M,
            modes=("dynamic", "kinematic"),
            default_controller="choirbot.controller:UnicycleVelocityController",
            wheels=BURGER,
            urdf="turtlebot3_burger.urdf",
        ),
        # ChoiRbot's SingleIntegrator and DoubleIntegrator, with limits a lab robot has.
        RobotModel(
            "single_integrator",
            input="velocity",
            command_topic="velocity",
            max_speed=1.0,
            footprint_radius=0.1,
            modes=("integrator",),
        ),
        # A Crazyflie 2.x (choirbot.core.quadrotor): it takes Crazyswarm2's full-state
        # setpoints, which its controller makes of the guidance's 3-D velocity.
        RobotModel(
            "crazyflie",
            input="velocity",
            command_topic="cmd_full_state",
            max_speed=1.0,
            footprint_radius=0.06,
            modes=("rigid", "kinematic"),
            default_controller="choirbot.controller:FullStateController",
            dims=3,
            max_acceleration=5.0,  # its controller's tilt bound, 30 degrees: g tan 30 = 5.7 m/s^2, rounded down
            other_inputs=("acceleration",),  # ChoiRbot's bearing formation of quadrotors
            physics_hz=240.0,
            robot_names="cf{}",
            stop_services=("notify_setpoints_stop", "land"),
            # a landing is no zero command, to be undone by the next: not for a stall of a
            # loaded machine (seen: 0.25 s in a rehearsal beside two busy loops)
            watchdog_timeout_s=1.0,
        ),
        RobotModel(
            "double_integrator",
            input="acceleration",
            command_topic="acceleration",
            max_speed=1.0,
            max_acceleration=1.0,
            footprint_radius=0.1,
            modes=("integrator",),
        ),
    )
}


#: The simulator's parameters (:mod:`sim_bridge.simulator`) that make its TurtleBot3s
#: behave as real Jazzy ones do (``turtlebot3_bringup`` with a namespace,
#: ``param/burger.yaml``): TwistStamped commands, frames prefixed by the namespace and
#: broadcast on /tf, odometry from zero where the robot boots at about 20 Hz, commands
#: truncated to 0.01 m/s and 0.01 rad/s and clamped by the firmware, and no cmd_vel
#: timeout: the last command runs until another comes.
REAL_TURTLEBOT3 = {
    "enable_stamped_cmd_vel": True,
    "frame_prefix": True,
    "publish_tf": True,
    "odom_from_start": True,
    "odom_rate_hz": 20.0,
    "command_step": TURTLEBOT3_COMMAND_STEP,
    "firmware_max_linear": BURGER_FIRMWARE.max_linear,
    "firmware_max_angular": BURGER_FIRMWARE.max_angular,
    "cmd_vel_timeout_sec": 0.0,
}

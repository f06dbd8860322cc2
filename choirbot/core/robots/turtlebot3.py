"""The TurtleBot3 Burger: a differential-drive robot on ``cmd_vel``, as Jazzy's."""

from __future__ import annotations

from dataclasses import dataclass

from choirbot.core.robots.model import RobotModel
from choirbot.core.unicycle import BURGER, BURGER_FIRMWARE, BURGER_FOOTPRINT_RADIUS_M, TURTLEBOT3_COMMAND_STEP

#: The physics rate of wheeled robots' worlds (Hz), the kinematic one's too: each clock
#: tick's arc integrated in the same steps as the wheels'.
WHEELS_PHYSICS_HZ = 200.0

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


@dataclass(frozen=True)
class WheeledModel(RobotModel):
    """A differential-drive robot: its wheels' limits, and their physics rate in every world."""

    def physics_rate(self, mode: str, clock_hz: float) -> float:
        return WHEELS_PHYSICS_HZ


TURTLEBOT3_BURGER = WheeledModel(
    "turtlebot3_burger",
    input="velocity",
    command_topic="cmd_vel",
    max_speed=BURGER.max_linear,
    max_angular=BURGER.max_angular,
    footprint_radius=BURGER_FOOTPRINT_RADIUS_M,
    worlds={"dynamic": "sim_bridge.world:DiffDriveWorld", "kinematic": "sim_bridge.world:KinematicWorld"},
    codec="choirbot.ros.commands:TwistCodec",
    port="sim_bridge.ports:WheeledPort",
    safety="choirbot.core.safety_maps:UnicycleSafety",
    default_controller="choirbot.controller:UnicycleVelocityController",
    wheels=BURGER,
    urdf="turtlebot3_burger.urdf",
    holonomic=False,
    stampable=True,
    rehearsal=REAL_TURTLEBOT3,
)

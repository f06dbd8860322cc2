"""The simulator's worlds by its ``mode``: what each robot model is simulated in
(:attr:`choirbot.core.robots.RobotModel.modes`)."""

from __future__ import annotations

from collections.abc import Callable

from choirbot.core.robots import RobotModel

from .quadrotor_world import QuadrotorWorld
from .world import DiffDriveWorld, IntegratorWorld, KinematicWorld, World

#: The worlds by the simulator's ``mode``; each is built from (physics_dt_sec, model).
WORLDS: dict[str, Callable[[float, RobotModel], World]] = {
    "dynamic": DiffDriveWorld,
    "kinematic": KinematicWorld,
    "integrator": IntegratorWorld,
    "rigid": QuadrotorWorld,
}

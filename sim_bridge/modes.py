"""The simulator's worlds by its ``mode``: what each robot model is simulated in
(:attr:`choirbot.core.robots.RobotModel.modes`)."""

from __future__ import annotations

from collections.abc import Callable

from choirbot.core.robots import RobotModel

from .point_flyers import PointFlyerWorld
from .quadrotor_world import QuadrotorWorld
from .world import DiffDriveWorld, IntegratorWorld, KinematicWorld, World


def _kinematic(physics_dt_sec: float, model: RobotModel) -> World:
    """Robots that follow their commands exactly: unicycles, or flyers as points."""
    return (PointFlyerWorld if model.flies else KinematicWorld)(physics_dt_sec, model)


#: The worlds by the simulator's ``mode``; each is built from (physics_dt_sec, model).
WORLDS: dict[str, Callable[[float, RobotModel], World]] = {
    "dynamic": DiffDriveWorld,
    "kinematic": _kinematic,
    "integrator": IntegratorWorld,
    "rigid": QuadrotorWorld,
}

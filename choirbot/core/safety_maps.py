"""What a safety filter keeps safe, by robot model: the command it filters as an array,
the barrier that filters it (:mod:`choirbot.core.safety`), the keep-right rule out of a
deadlock, how fast a command moves the filtered point, and what stops the robot.

A model names its map (:attr:`choirbot.core.robots.RobotModel.safety`); the filter
node (:mod:`choirbot.safety`) builds it once and asks it, whichever robot it serves.
"""

from __future__ import annotations

import numpy as np

from choirbot.core.robots.model import RobotModel
from choirbot.core.safety import (
    DEFAULT_DI_GAIN,
    DEFAULT_GAIN,
    Filtered,
    double_integrator_filter,
    keep_right,
    single_integrator_filter,
    unicycle_filter,
    unicycle_keep_right,
)

#: Braking gain (1/s) of a double integrator the filter stops.
STOP_BRAKE_GAIN = 2.0


class IntegratorSafety:
    """An integrator's (or a flyer's law's input): a velocity, or with ``order`` 2 an
    acceleration, of the model's ``dims``, within ``limit`` (0: the model's largest
    speed or acceleration); ``gain`` 0: the default barrier gain for what it filters.
    Others are seen at their (K, 4) poses (x, y, yaw, z) and (K, dims) velocities."""

    def __init__(self, model: RobotModel, order: int, distance: float, gain: float, limit: float,
                 projection: float) -> None:  # fmt: skip
        self.dims, self.order, self.distance = model.dims, order, distance
        self.gain = gain if gain > 0 else (DEFAULT_DI_GAIN if order == 2 else DEFAULT_GAIN)
        self.limit = limit if limit > 0 else (model.max_acceleration if order == 2 else model.max_speed)

    def solve(self, nominal: np.ndarray, position: np.ndarray, yaw: float, velocity: np.ndarray | None,
              poses: np.ndarray, velocities: np.ndarray) -> Filtered:  # fmt: skip
        """The nearest safe command to ``nominal``, for a robot at ``position`` (3,)."""
        where = poses[:, [0, 1, 3]] if self.dims == 3 else poses[:, :2]
        if self.order == 2:
            return double_integrator_filter(
                nominal, position, velocity, where, velocities,
                safety_distance=self.distance, gain=self.gain, limit=self.limit, dims=self.dims,
            )  # fmt: skip
        return single_integrator_filter(nominal, position, where, safety_distance=self.distance, gain=self.gain,
                                        limit=self.limit, dims=self.dims)  # fmt: skip

    def keep_right(self, nominal: np.ndarray, yaw: float) -> np.ndarray:
        return keep_right(nominal)

    def speed(self, command: np.ndarray) -> float:
        return float(np.linalg.norm(command))

    def reachable_speed(self, nominal: np.ndarray) -> float:
        """How much of ``nominal`` the robot could follow at all: up to its limit. A law
        that asks for more than that is slowed by the limit, not held by others (the
        deadlock rule compares what the filter lets through with this)."""
        return min(self.speed(nominal), self.limit)

    def stop(self, velocity: np.ndarray | None) -> np.ndarray:
        """Zero, or a double integrator's brake on its (world) ``velocity``, if known."""
        if self.order == 2 and velocity is not None:
            return -STOP_BRAKE_GAIN * velocity[: self.dims]
        return np.zeros(self.dims)


class UnicycleSafety:
    """A unicycle's: its (v, w), the barrier on a point ``projection`` m ahead of its
    axle, within its wheels' limits."""

    def __init__(self, model: RobotModel, order: int, distance: float, gain: float, limit: float,
                 projection: float) -> None:  # fmt: skip
        self.distance, self.projection, self.wheels = distance, projection, model.wheels
        self.gain = gain if gain > 0 else DEFAULT_GAIN  # the wheels' limits bound it, not ``limit``

    def solve(self, nominal: np.ndarray, position: np.ndarray, yaw: float, velocity: np.ndarray | None,
              poses: np.ndarray, velocities: np.ndarray) -> Filtered:  # fmt: skip
        state = np.array([position[0], position[1], yaw])
        return unicycle_filter(*nominal, state, poses[:, :3], safety_distance=self.distance, limits=self.wheels,
                               gain=self.gain, projection_distance=self.projection)  # fmt: skip

    def keep_right(self, nominal: np.ndarray, yaw: float) -> np.ndarray:
        return np.array(unicycle_keep_right(*nominal, yaw, self.projection))

    def speed(self, command: np.ndarray) -> float:
        """How fast the command moves its projection point."""
        return float(np.hypot(command[0], self.projection * command[1]))

    def reachable_speed(self, nominal: np.ndarray) -> float:
        """A unicycle's command comes from its controller, within its wheels' limits."""
        return self.speed(nominal)

    def stop(self, velocity: np.ndarray | None) -> np.ndarray:
        return np.zeros(2)

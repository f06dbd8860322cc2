"""The planner layer: a goal in, the velocity that takes the robot there, and whether it
has arrived, in plain numpy (no rclpy).

A straight path at most ``max_speed`` fast, slowing in the last ``max_speed / gain``
metres; the robot's controller turns the velocity into its own commands within its
limits (a TurtleBot3's :class:`~choirbot.controller.UnicycleVelocityController`, an
integrator takes it as it is), and its safety filter, if it has one, keeps it clear of
the others on the way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from choirbot.core.leader_follower import waypoint_velocity


@dataclass(frozen=True)
class PointToPointPlanner:
    """ChoiRbot's point-to-point planner: ``gain`` (1/s), ``max_speed`` (m/s), and
    ``arrival_m``: within it of the goal, the robot has arrived (and stops)."""

    gain: float = 1.0
    max_speed: float = 0.22
    arrival_m: float = 0.1

    def __post_init__(self) -> None:
        for name in ("gain", "max_speed", "arrival_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")

    def arrived(self, position: np.ndarray, goal: np.ndarray) -> bool:
        return bool(np.linalg.norm(np.asarray(goal, dtype=float) - position[:2]) <= self.arrival_m)

    def velocity(self, position: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The planar velocity (2,) towards ``goal``; zero once arrived."""
        if self.arrived(position, goal):
            return np.zeros(2)
        return waypoint_velocity(position[:2], goal, self.gain, self.max_speed)

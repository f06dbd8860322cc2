"""Go to goal: each robot drives straight to its own goal, blind to the others."""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.leader_follower import waypoint_velocity
from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.distributed_control import DistributedControlGuidance


def _goals(scenario: Any) -> list[list[float]]:
    if scenario.target is None:
        raise ScenarioError("guidance.parameters.goals is not given, and there is no target to take them from")
    return scenario.target[:, : scenario.model.dims].tolist()


def _distances(positions: np.ndarray, scenario: Any) -> tuple[np.ndarray, list[str]]:
    goals = scenario.parameter("goals")
    return np.linalg.norm(positions - goals, axis=1), [f"agent {i}" for i in range(len(goals))]


def _markers(goals: np.ndarray) -> np.ndarray:
    """The goals as a path of separate points (a NaN row after each breaks the line)."""
    return np.stack([goals, np.full_like(goals, np.nan)], axis=1).reshape(-1, goals.shape[1])


class GoToGoalGuidance(DistributedControlGuidance):
    """``u_i = gain (goal_i - p_i)``, at most ``max_speed``
    (:func:`choirbot.core.leader_follower.waypoint_velocity`). It knows nothing of the
    other robots, nor needs a graph: keeping robots apart is the safety filter's job
    (``safety:`` in the scenario). ``goals``: per agent its goal (x, y; a flyer's x, y,
    z) in metres; by default the scenario's target."""

    computes = "velocity"
    gain = LawParameter(1.0, "position gain (1/s)", positive=True)
    max_speed = LawParameter(kind="float", positive=True, derive=lambda sc: sc.model.max_speed,
                             description="top speed (m/s; by default, the robot model's)")  # fmt: skip
    goals = LawParameter(kind="floats", per_agent=True, description="this agent's goal, m: (x, y), a flyer's (x, y, z)",
                         derive=_goals)  # fmt: skip
    convergence = Convergence(
        name="max distance to goal",
        key="max_goal_distance_m",
        components=_distances,
        plot_file="goal_distances.png",
        goal=lambda positions, scenario: _markers(scenario.parameter("goals")),
        goal_label="goals",
    )

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        return waypoint_velocity(self.current_pose.position[: self.dims], self.goals, self.gain, self.max_speed)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        goals = np.asarray(scenario.guidance.parameters["goals"], dtype=float)
        dims = scenario.model.dims
        if goals.shape != (scenario.n, dims):
            where = "(x, y, z)" if dims == 3 else "(x, y)"
            raise ScenarioError(f"guidance.parameters.goals must hold one {where} per agent (N = {scenario.n}), "
                                f"got shape {goals.shape}")  # fmt: skip

"""Leader-follower: Robotarium's ``leader_follower``, on the formation law."""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.graphs import edges
from choirbot.core.leader_follower import leader_follower_errors, next_waypoint, waypoint_velocity
from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.formation import FormationControlGuidance


def _errors(positions: np.ndarray, scenario: Any) -> np.ndarray:
    goal = scenario.parameter("waypoints")[-1]
    return leader_follower_errors(positions, scenario.parameter("weights"), scenario.leaders[0], goal)


class LeaderFollowerGuidance(FormationControlGuidance):
    """The leader (the scenario's one ``leaders`` entry) heads for each of its
    ``waypoints`` in turn (:func:`choirbot.core.leader_follower.waypoint_velocity`)
    and stops at the last; the followers run the formation law on their edges (the
    leader's included), at the ``weights`` distances (by default the target's)."""

    computes = "velocity"
    waypoints = LawParameter(kind="matrix", columns=2, description="the leader's waypoints, in order (m)")
    leader_gain = LawParameter(0.8, "the leader's position gain (1/s)", positive=True)
    leader_speed = LawParameter(0.15, "the leader's top speed (m/s)", positive=True)
    close_enough = LawParameter(0.1, "distance at which the leader heads for its next waypoint (m)", positive=True)
    convergence = Convergence(
        name="max distance error, the leader's to its last waypoint included",
        key="max_leader_follower_error_m",
        components=lambda positions, scenario: (
            _errors(positions, scenario),
            [f"{i}-{j}" for i, j in edges(scenario.parameter("weights"))] + ["leader to goal"],
        ),
        plot_file="leader_follower_errors.png",
        goal=lambda positions, scenario: scenario.parameter("waypoints"),
        goal_label="the leader's waypoints",
    )

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.waypoint = 0  # the leader's current waypoint: where it is heading

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        if not self.is_leader:
            return super().evaluate_velocity(neigh_data)
        p = self.current_pose.position[:2]
        self.waypoint = next_waypoint(self.waypoint, p, self.waypoints, self.close_enough)
        return waypoint_velocity(p, self.waypoints[self.waypoint], self.leader_gain, self.leader_speed)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        if len(scenario.leaders) != 1:
            raise ScenarioError(f"leaders must name the one leader (leaders: [0]), got {scenario.leaders}")

"""Containment on a time-varying graph: ChoiRbot's ``TimeVaryingContainmentGuidance``."""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.containment import containment_velocity, convex_hull, hull_distances
from choirbot.core.graphs import unreached
from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.distributed_control import DistributedControlGuidance


def _hull_path(positions: np.ndarray, scenario: Any) -> np.ndarray:
    hull = convex_hull(positions[scenario.leaders])
    return np.vstack([hull, hull[:1]])


class ContainmentGuidance(DistributedControlGuidance):
    """Leaders (the scenario's ``leaders``) stand still; every follower applies
    ``u_i = gain * sum_j (p_j - p_i)`` over the neighbours it hears this round (see
    :func:`choirbot.core.containment.containment_velocity`). A time-varying graph
    (``graph: {time_varying: {p, seed}}`` in the scenario) draws those each round."""

    computes = "velocity"
    gain = LawParameter(0.1, "containment gain (1/s)", positive=True)
    convergence = Convergence(
        name="max distance to the leaders' hull",
        key="max_hull_distance_m",
        components=lambda positions, scenario: (
            hull_distances(positions, scenario.leaders),
            [f"agent {i}" for i in scenario.followers],
        ),
        report=lambda positions, scenario: {
            "final_hull_distances_m": hull_distances(positions, scenario.leaders).tolist()
        },
        plot_file="hull_distance.png",
        goal=_hull_path,
        goal_label="leaders' hull",
    )

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        if self.is_leader:
            return np.zeros(3)
        return containment_velocity(self.current_pose.position, neigh_data, self.gain)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        """Containment needs leaders, and a path from a leader to every follower."""
        if not scenario.leaders:
            raise ScenarioError("leaders is empty: containment needs the ids of its leaders (leaders: [0, 1, 2])")
        lost = unreached(scenario.adjacency, scenario.leaders)
        if lost:
            raise ScenarioError(f"followers {lost} hear no leader, even through other followers: add edges")

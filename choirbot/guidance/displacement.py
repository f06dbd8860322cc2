"""Displacement-based formation control: each agent needs only its own place."""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.containment import containment_velocity
from choirbot.core.displacement import displacement_errors, max_displacement_error
from choirbot.core.graphs import edges
from choirbot.core.metrics import Convergence, procrustes_error
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.distributed_control import DistributedControlGuidance


def _places(scenario: Any) -> np.ndarray:
    if scenario.target is None:
        raise ScenarioError("the displacement law needs the formation: give a target (or target_position)")
    return scenario.target


class DisplacementFormationGuidance(DistributedControlGuidance):
    """Displacement-based formation control (see :mod:`choirbot.core.displacement`):
    agent i tells its neighbours ``s_i = p_i - t_i`` and moves by
    ``u_i = gain * sum_j (s_j - s_i)``.

    Parameters: ``gain`` (1/s) and ``target_position``: per agent its place t_i in the
    formation (x, y, z; by default the scenario's target). Each agent's parameters are
    three numbers, whatever the team's size: the law of ``large_team.yaml``.
    """

    computes = "velocity"
    gain = LawParameter(0.5, "displacement formation gain (1/s)", positive=True)
    target_position = LawParameter(kind="floats", per_agent=True, length=3, derive=_places,
                                   description="this agent's place in the formation (m)")  # fmt: skip
    convergence = Convergence(
        name="max displacement error",
        key="max_displacement_error_m",
        metric=lambda positions, scenario: max_displacement_error(positions, scenario.target, scenario.edge_ends),
        components=lambda positions, scenario: (
            displacement_errors(positions, scenario.target, scenario.edge_ends),
            [f"{i}-{j}" for i, j in edges(scenario.adjacency)],
        ),
        report=lambda positions, scenario: {
            "final_shape_error_procrustes_m": procrustes_error(positions, scenario.target[:, : positions.shape[1]])
        },
        plot_file="displacement_errors.png",
    )

    def shared_state(self) -> np.ndarray:
        """s_i: where the agent is, less its place in the formation."""
        return self.current_pose.position - np.asarray(self.target_position, dtype=float)

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        return containment_velocity(self.shared_state(), neigh_data, self.gain)

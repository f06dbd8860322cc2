"""Aggregative optimisation (ChoiRbot's ``AggregativeGuidance``): multi-robot
surveillance by aggregative gradient tracking (:mod:`choirbot.core.aggregative`). Each
robot follows its own iterate, which the team drives to the optimum of
``sum_i g_int |x_i - p_i|^2 + g_tgt |sigma - b|^2 + g_shape |x_i - sigma|^2``,
``sigma`` the team's barycentre, each robot knowing only its own intruder ``p_i``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.aggregative import AggregativeAgent, Surveillance, metropolis_weight
from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.optimization import OptimizationGuidance


def _cost(scenario: Any) -> Surveillance:
    g = {name: float(scenario.parameter(name)) for name in ("g_int", "g_tgt", "g_shape")}
    return Surveillance(scenario.parameter("target"), **g)


def _distances(positions: np.ndarray, scenario: Any) -> tuple[np.ndarray, list[str]]:
    optimum = _cost(scenario).optimum(scenario.parameter("intruders"))
    return np.linalg.norm(positions - optimum, axis=1), [f"agent {i}" for i in range(len(optimum))]


def _optimum_marks(positions: np.ndarray, scenario: Any) -> np.ndarray:
    """Each robot's optimum joined to its intruder, and the team's barycentre (where the
    robots are) to the target: pieces of two points each (NaN rows break the path)."""
    optimum = _cost(scenario).optimum(scenario.parameter("intruders"))
    ends = [
        *zip(optimum, scenario.parameter("intruders"), strict=True),
        (positions.mean(axis=0), scenario.parameter("target")),
    ]
    return np.array([point for a, b in ends for point in (a, b, (np.nan, np.nan))])


class AggregativeGuidance(OptimizationGuidance):
    """One solve that lasts the run: every round each robot mixes its trackers of the
    barycentre and of the gradients' mean (``s_i``, ``y_i``) with its neighbours'
    (Metropolis weights, from each one's degree, which its message carries), steps its
    iterate ``x_i``, and drives towards it (the planner). Its message: ``[s_i, y_i,
    (degree, 0)]``, (3, 2). The run is judged by each robot's distance to the centralised
    optimum, in closed form; the graph must be undirected."""

    intruders = LawParameter(kind="floats", per_agent=True, length=2, description="this robot's intruder (x, y), m")
    target = LawParameter(kind="floats", length=2, description="the target the barycentre protects (x, y), m")
    g_int = LawParameter(1.0, "weight of each robot's distance to its intruder")
    g_tgt = LawParameter(1.0, "weight of the barycentre's distance to the target")
    g_shape = LawParameter(0.0, "weight of each robot's distance to the barycentre")
    stepsize = LawParameter(0.05, "the iterates' step size", positive=True)
    max_rounds = LawParameter(10**9, "most rounds the solve may take (it lasts the run)", positive=True)
    convergence = Convergence(
        name="max distance to the optimum",
        key="max_optimum_distance_m",
        components=_distances,
        plot_file="optimum_distances.png",
        goal=_optimum_marks,
        goal_label="optimum - intruder, barycentre - target",
    )

    def message_shape(self) -> tuple[int, ...]:
        return (3, 2)

    def begin_solve(self) -> None:
        cost = Surveillance(np.array(self.target), self.g_int, self.g_tgt, self.g_shape)
        self.agent = AggregativeAgent(cost, np.array(self.intruders), self.current_pose.position[:2], self.stepsize)
        self.goal = self.agent.x

    def message(self) -> np.ndarray:
        return np.vstack([self.agent.message(), [len(self.in_neighbors), 0.0]])

    def update(self, received: list[np.ndarray]) -> bool:
        weights = [metropolis_weight(len(self.in_neighbors), m[2, 0]) for m in received]
        self.agent.update(1.0 - sum(weights), [(w, m[:2]) for w, m in zip(weights, received, strict=True)])
        self.goal = self.agent.x
        return False  # it lasts the run

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        super().check_scenario(scenario)
        a = scenario.adjacency
        if not np.array_equal(a != 0, (a != 0).T):
            raise ScenarioError(f"{scenario.guidance.cls} mixes with Metropolis weights: the graph must be undirected")
        try:
            _cost(scenario)
        except ValueError as exc:
            raise ScenarioError(f"guidance.parameters: {exc}") from None

"""Aggregative optimisation (ChoiRbot's ``AggregativeGuidance``): multi-robot
surveillance by aggregative gradient tracking (:mod:`choirbot.core.aggregative`). Each
robot follows its own iterate, which the team drives to the optimum of
``sum_i g_int |x_i - p_i|^2 + g_tgt |sigma - b|^2 + g_shape |x_i - sigma|^2``,
``sigma`` the team's barycentre, each robot knowing only its own intruder ``p_i``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.aggregative import AggregativeAgent, Intruders, Surveillance, metropolis_weight, moving_intruder
from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.optimization import OptimizationGuidance


def _cost(scenario: Any) -> Surveillance:
    g = {name: float(scenario.parameter(name)) for name in ("g_int", "g_tgt", "g_shape")}
    return Surveillance(scenario.parameter("target"), **g)


def _intruders(scenario: Any) -> Intruders:
    radius, period = (float(scenario.parameter(name)) for name in ("intruder_radius_m", "intruder_period_s"))
    return Intruders(scenario.parameter("intruders"), radius, period)


def _distances(positions: np.ndarray, scenario: Any, t: float) -> tuple[np.ndarray, list[str]]:
    optimum = _cost(scenario).optimum(_intruders(scenario).at(t))
    return np.linalg.norm(positions - optimum, axis=1), [f"agent {i}" for i in range(len(optimum))]


def _optimum_marks(positions: np.ndarray, scenario: Any, t: float) -> np.ndarray:
    """Each robot's optimum joined to its intruder, and the team's barycentre (where the
    robots are) to the target: pieces of two points each (NaN rows break the path)."""
    intruders = _intruders(scenario).at(t)
    optimum = _cost(scenario).optimum(intruders)
    ends = [*zip(optimum, intruders, strict=True), (positions.mean(axis=0), scenario.parameter("target"))]
    return np.array([point for a, b in ends for point in (a, b, (np.nan, np.nan))])


def _tracking(times: np.ndarray, positions: np.ndarray, scenario: Any) -> dict:
    """With moving intruders, the distance to the moving optimum over the run: its
    largest over the last half, and its mean there."""
    if float(scenario.parameter("intruder_radius_m")) == 0 or len(times) < 2:
        return {}
    error = np.array([_distances(p, scenario, t)[0].max() for p, t in zip(positions, times, strict=True)])
    late = error[times >= (times[0] + times[-1]) / 2]
    return {"tracking": {"max_m_last_half": float(late.max()), "mean_m_last_half": float(late.mean()),
                         "max_m": float(error.max())}}  # fmt: skip


class AggregativeGuidance(OptimizationGuidance):
    """One solve that lasts the run: every round each robot mixes its trackers of the
    barycentre and of the gradients' mean (``s_i``, ``y_i``) with its neighbours'
    (Metropolis weights, from each one's degree, which its message carries), steps its
    iterate ``x_i``, and drives towards it (the planner). Its message: ``[s_i, y_i,
    (degree, 0)]``, (3, 2). The run is judged by each robot's distance to the centralised
    optimum, in closed form; the graph must be undirected. With ``intruder_radius_m``
    the intruders circle their points (:class:`~choirbot.core.aggregative.Intruders`),
    each robot computing where its own is, and the team tracks the moving optimum."""

    intruders = LawParameter(kind="floats", per_agent=True, length=2, description="this robot's intruder (x, y), m")
    intruder_radius_m = LawParameter(0.0, "each intruder circles its point at this radius (m; 0: still)")
    intruder_period_s = LawParameter(60.0, "the intruders' period: once round every this many seconds", positive=True)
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
        record_report=_tracking,
        timed=True,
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
        t = self.round_number / self.update_frequency
        self.agent.intruder = moving_intruder(self.intruders, self.agent_id, self.n_agents, self.intruder_radius_m,
                                              self.intruder_period_s, t)  # fmt: skip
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
            _cost(scenario), _intruders(scenario)
        except ValueError as exc:
            raise ScenarioError(f"guidance.parameters: {exc}") from None

"""Bearing-based formation control of double integrators (and of quadrotors through their
acceleration): ChoiRbot's
``BearingFormationControlGuidance``."""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.bearing import bearing_acceleration, bearing_errors, bearing_goal, desired_bearings
from choirbot.core.graphs import edge_path, validate_undirected
from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.distributed_control import DistributedControlGuidance


def _bearings(scenario: Any) -> np.ndarray:
    if scenario.target is None:
        raise ScenarioError("guidance.parameters.bearings is missing, and there is no target to take them from")
    return desired_bearings(scenario.target, scenario.adjacency)


def _check_bearings(value: Any, scenario: Any) -> None:
    """Unit bearings (N per agent: the parameter's ``length``), planar for robots in the
    plane, on the graph's edges only, opposite on each edge."""
    g = np.asarray(value, dtype=float)
    edge = scenario.adjacency.T > 0  # edge[i, j]: i hears j
    stray = np.argwhere(~edge & np.any(g != 0, axis=2))
    if len(stray):
        i, j = stray[0]
        raise ScenarioError(f"bearings[{i}][{j}] must be zero: {i} does not hear {j}")
    for i, j in np.argwhere(edge):
        planar = scenario.model.dims == 2
        if (planar and g[i, j, 2] != 0) or abs(np.linalg.norm(g[i, j]) - 1) > 1e-6:
            kind = "a planar unit vector" if planar else "a unit vector"
            raise ScenarioError(f"bearings[{i}][{j}] (from {i} to its neighbour {j}) must be {kind}")
        if edge[j, i] and not np.allclose(g[j, i], -g[i, j], atol=1e-6):
            raise ScenarioError(f"bearings[{j}][{i}] must be the opposite of bearings[{i}][{j}]")


def _placed(positions: np.ndarray, scenario: Any) -> np.ndarray:
    """Where the bearings and the leaders' current positions (N, d) put every robot (N, d)."""
    leaders, d = scenario.leaders, positions.shape[1]
    return bearing_goal(scenario.parameter("bearings")[:, :, :d], leaders, positions[leaders])


def _errors(positions: np.ndarray, scenario: Any) -> np.ndarray:
    return bearing_errors(positions, scenario.parameter("bearings"), scenario.leaders)


class BearingFormationGuidance(DistributedControlGuidance):
    """Followers apply ``u_i = -sum_j P_ij [kp (p_i - p_j) + kd (v_i - v_j)]``, an
    acceleration, with ``P_ij = I - g_ij g_ij^T`` from the desired bearings (see
    :mod:`choirbot.core.bearing`); leaders (the scenario's ``leaders``) stand still.
    ``bearings``: per agent, its unit bearing to every agent (N rows of 3, zero where
    there is no edge); by default those of the scenario's target."""

    shares_velocity = True
    computes = "acceleration"
    kp = LawParameter(1.0, "position gain (1/s^2)", positive=True)
    kd = LawParameter(5.0, "velocity gain (1/s)", positive=True)
    bearings = LawParameter(
        kind="matrix", columns=3, per_agent=True, length="N", description="unit bearing to each agent",
        derive=_bearings, check=_check_bearings,
    )  # fmt: skip
    convergence = Convergence(
        name="max distance to the bearings' positions",
        key="max_bearing_error_m",
        components=lambda positions, scenario: (
            _errors(positions, scenario),
            [f"agent {i}" for i in scenario.followers],
        ),
        plot_file="bearing_errors.png",
        goal=lambda positions, scenario: edge_path(_placed(positions, scenario), scenario.adjacency),
        goal_label="positions the bearings fix",
    )

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        if self.is_leader:
            return np.zeros(3)
        pose = self.current_pose
        states = {j: (data[:3], data[3:]) for j, data in neigh_data.items()}
        return bearing_acceleration(pose.position, pose.world_velocity, states, self.bearings, self.kp, self.kd)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        """Leaders, an undirected graph (then the followers converge wherever their
        positions are fixed), and bearings that fix every follower."""
        if not scenario.leaders:
            raise ScenarioError("leaders is empty: the bearing formation needs leaders to fix its scale and place")
        validate_undirected(scenario.adjacency, "bearing law")
        _placed(scenario.initial_positions[:, : scenario.model.dims], scenario)

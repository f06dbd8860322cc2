"""Bearing-based formation control of double integrators: ChoiRbot's
``BearingFormationControlGuidance``."""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.bearing import bearing_acceleration, bearing_errors, bearing_goal, desired_bearings
from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.distributed_control import DistributedControlGuidance


def _bearings(scenario: Any) -> np.ndarray:
    if scenario.target is None:
        raise ScenarioError("guidance.parameters.bearings is missing, and there is no target to take them from")
    return desired_bearings(scenario.target, scenario.adjacency)


def _check_bearings(value: Any, scenario: Any) -> None:
    bearings = np.asarray(value, dtype=float)
    if bearings.shape != (scenario.n, scenario.n, 3):
        raise ScenarioError(f"must hold, per agent, N = {scenario.n} bearings of 3 numbers, got {bearings.shape}")
    for j, i in zip(*np.nonzero(scenario.adjacency), strict=True):
        if abs(np.linalg.norm(bearings[i, j]) - 1) > 1e-6:
            raise ScenarioError(f"bearings[{i}][{j}] (from {i} to its neighbour {j}) must be a unit vector")


def _goal(positions: np.ndarray, scenario: Any) -> np.ndarray:
    goal = bearing_goal(scenario.parameter("bearings")[:, :, :2], scenario.leaders, positions[scenario.leaders])
    return np.vstack([goal, goal[:1]])


class BearingFormationGuidance(DistributedControlGuidance):
    """Followers apply ``u_i = -sum_j P_ij [kp (p_i - p_j) + kd (v_i - v_j)]``, an
    acceleration, with ``P_ij = I - g_ij g_ij^T`` from the desired bearings (see
    :mod:`choirbot.core.bearing`); leaders (the scenario's ``leaders``) stand still.
    ``bearings``: per agent, its unit bearing to every agent (N rows of 3, zero where
    there is no edge); by default those of the scenario's target."""

    shares_velocity = True
    kp = LawParameter(1.0, "position gain (1/s^2)", positive=True)
    kd = LawParameter(5.0, "velocity gain (1/s)", positive=True)
    bearings = LawParameter(
        kind="matrix", columns=3, per_agent=True, description="unit bearing to each agent", derive=_bearings,
        check=_check_bearings,
    )  # fmt: skip
    convergence = Convergence(
        name="max distance to the bearings' positions",
        key="max_bearing_error_m",
        metric=lambda positions, scenario: float(
            np.max(bearing_errors(positions, scenario.parameter("bearings"), scenario.leaders))
        ),
        tolerance_m=0.05,
        hold_s=2.0,
        components=lambda positions, scenario: (
            bearing_errors(positions, scenario.parameter("bearings"), scenario.leaders),
            [f"agent {i}" for i in scenario.followers],
        ),
        plot_file="bearing_errors.png",
        goal=_goal,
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
        """Leaders, on double integrators, and bearings that fix every follower."""
        if not scenario.leaders:
            raise ScenarioError("leaders is empty: the bearing formation needs leaders to fix its scale and place")
        if scenario.model.input != "acceleration":
            raise ScenarioError(f"the bearing law computes accelerations: a {scenario.robot} takes velocities")
        leaders = scenario.leaders
        bearing_goal(scenario.parameter("bearings")[:, :, :2], leaders, scenario.initial_positions[leaders, :2])

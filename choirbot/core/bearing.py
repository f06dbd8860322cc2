"""Bearing-based formation control of double integrators, plain numpy.

The target shape fixes a unit bearing ``g_ij = (t_j - t_i) / |t_j - t_i|`` on every
edge; ``P_ij = I - g_ij g_ij^T`` projects onto the directions orthogonal to it. Each
follower applies ``u_i = -sum_j P_ij [kp (p_i - p_j) + kd (v_i - v_j)]`` (Zhao and
Zelazo's law, as ChoiRbot's ``BearingFormationControlGuidance``); leaders stand still.
Bearings say nothing of scale or position: the leaders fix those, and with them, when
the bearing Laplacian of the followers is invertible, where every follower must end
(:func:`bearing_goal`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from choirbot.errors import ScenarioError


def desired_bearings(target: np.ndarray, adjacency: np.ndarray) -> np.ndarray:
    """``g[i, j]``: the unit bearing from i to j in the target, for every in-neighbour j
    of i (``adjacency[j, i] = 1``); zero rows elsewhere. Shape (N, N, d).

    :raises ScenarioError: when two neighbours share a target position (no bearing).
    """
    target = np.asarray(target, dtype=float)
    n = len(target)
    g = np.zeros((n, n, target.shape[1]))
    for j, i in zip(*np.nonzero(adjacency), strict=True):
        d = target[j] - target[i]
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            raise ScenarioError(f"target positions of neighbours {i} and {j} coincide: no bearing between them")
        g[i, j] = d / norm
    return g


def projection(g: np.ndarray) -> np.ndarray:
    """``I - g g^T``: the orthogonal projection onto the complement of unit vector g."""
    g = np.asarray(g, dtype=float)
    return np.eye(len(g)) - np.outer(g, g)


def bearing_acceleration(
    p_i: np.ndarray,
    v_i: np.ndarray,
    neighbor_states: Mapping[int, tuple[np.ndarray, np.ndarray]],
    bearings: np.ndarray,
    kp: float,
    kd: float,
) -> np.ndarray:
    """A follower's acceleration, ``-sum_j P_ij [kp (p_i - p_j) + kd (v_i - v_j)]``.

    :param p_i: own position (d,); ``v_i`` own velocity (d,), world frame.
    :param neighbor_states: ``{j: (p_j, v_j)}`` of the neighbours heard this round.
    :param bearings: own row of :func:`desired_bearings`, (N, d): entry j is g_ij.
    """
    u = np.zeros_like(p_i, dtype=float)
    for j, (p_j, v_j) in neighbor_states.items():
        u -= projection(bearings[j]) @ (kp * (p_i - p_j) + kd * (v_i - v_j))
    return u


def bearing_laplacian(bearings: np.ndarray) -> np.ndarray:
    """The (N d) x (N d) bearing Laplacian: block (i, j) is ``-P_ij`` for every edge (a
    bearing ``g_ij`` that is not zero) and block (i, i) the sum of agent i's ``P_ij``."""
    n, _, d = bearings.shape
    laplacian = np.zeros((n * d, n * d))
    for i in range(n):
        for j in range(n):
            if np.any(bearings[i, j]):
                p = projection(bearings[i, j])
                laplacian[i * d : (i + 1) * d, j * d : (j + 1) * d] -= p
                laplacian[i * d : (i + 1) * d, i * d : (i + 1) * d] += p
    return laplacian


def bearing_goal(bearings: np.ndarray, leaders: list[int], leader_positions: np.ndarray) -> np.ndarray:
    """Where the bearings put every robot, given the leaders' positions: the followers'
    ``p_f = -L_ff^-1 L_fl p_l``, the leaders where they are. Shape (N, d).

    :param bearings: :func:`desired_bearings` of the team (N, N, d).
    :param leader_positions: (len(leaders), d), in the order of ``leaders``.
    :raises ScenarioError: when the bearings and leaders leave a follower free.
    """
    n, _, d = bearings.shape
    followers = [i for i in range(n) if i not in leaders]
    rows = lambda ids: np.concatenate([np.arange(i * d, (i + 1) * d) for i in ids])  # noqa: E731
    laplacian = bearing_laplacian(bearings)
    l_ff = laplacian[np.ix_(rows(followers), rows(followers))]
    l_fl = laplacian[np.ix_(rows(followers), rows(leaders))]
    if np.linalg.matrix_rank(l_ff) < len(l_ff):
        raise ScenarioError(
            f"the bearings and the leaders {leaders} do not fix where the followers {followers} end "
            "(the followers' bearing Laplacian is singular): add edges or leaders"
        )
    goal = np.zeros((n, d))
    goal[leaders] = leader_positions
    goal[followers] = np.linalg.solve(l_ff, -l_fl @ np.asarray(leader_positions, dtype=float).ravel()).reshape(-1, d)
    return goal


def bearing_errors(positions: np.ndarray, bearings: np.ndarray, leaders: list[int]) -> np.ndarray:
    """Every follower's distance (m) to where the bearings and the leaders' current
    positions put it (:func:`bearing_goal`), in id order; positions (N, d), planar (d 2)
    or in space (d 3), and bearings (N, N, 3: their first d coordinates are used)."""
    d = positions.shape[1]
    goal = bearing_goal(bearings[:, :, :d], leaders, positions[leaders])
    followers = [i for i in range(len(positions)) if i not in leaders]
    return np.linalg.norm(positions[followers] - goal[followers], axis=1)

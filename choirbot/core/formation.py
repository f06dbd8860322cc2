"""Distance-based formation control: the law and its metrics, as plain numpy.

Positions are arrays of shape (N, d) (one row per robot, d = 2 or 3). The desired
distance matrix ``D`` has shape (N, N); ``D[i, j] > 0`` marks an edge of the graph.
Nothing here imports rclpy, so the math is tested and reused without ROS.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.graphs import edges, validate_undirected
from choirbot.errors import ScenarioError


def formation_velocity(
    x_i: np.ndarray, neighbor_positions: dict[int, np.ndarray], distances: np.ndarray, gain: float
) -> np.ndarray:
    """One agent's input of the distance-based law.

    ``u_i = gain * sum_j (|x_j - x_i|^2 - d_ij^2) (x_j - x_i)``

    :param x_i: own position, shape (d,).
    :param neighbor_positions: ``{j: x_j}``, each of shape (d,).
    :param distances: own row of the desired-distance matrix; entry j is d_ij (m).
    :param gain: law gain (1/(m^2 s)).
    :return: velocity u_i, shape (d,).
    """
    u = np.zeros_like(x_i, dtype=float)
    for j, x_j in neighbor_positions.items():
        e = np.asarray(x_j, dtype=float) - x_i
        u += gain * (e @ e - distances[j] ** 2) * e
    return u


def team_velocities(positions: np.ndarray, distances: np.ndarray, gain: float) -> np.ndarray:
    """The law for every robot at once (vectorised), shape (N, d); for integrators."""
    diff = positions[None, :, :] - positions[:, None, :]  # diff[i, j] = x_j - x_i
    sq = np.einsum("ijk,ijk->ij", diff, diff)
    weight = np.where(distances > 0, sq - distances**2, 0.0)
    return gain * np.einsum("ij,ijk->ik", weight, diff)


def edge_errors(positions: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """``|x_i - x_j| - d_ij`` for every edge, in the order of :func:`edges` (m)."""
    pairs = edges(distances)
    i, j = np.array(pairs).T
    return np.linalg.norm(positions[i] - positions[j], axis=1) - distances[i, j]


def max_edge_error(positions: np.ndarray, distances: np.ndarray) -> float:
    """Largest absolute edge-length error (m)."""
    return float(np.max(np.abs(edge_errors(positions, distances))))


def distances_from_shape(adjacency: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Desired distances of a target shape, on the edges of ``adjacency``."""
    diff = shape[:, None, :] - shape[None, :, :]
    return np.where(adjacency > 0, np.linalg.norm(diff, axis=2), 0.0)


def rigidity_matrix(positions: np.ndarray, edge_list: list[tuple[int, int]]) -> np.ndarray:
    """The rigidity matrix (E, d N) of a framework in d dimensions (the positions'
    columns): row (i, j) holds p_i - p_j at robot i's columns and p_j - p_i at robot j's."""
    n, d = positions.shape
    matrix = np.zeros((len(edge_list), d * n))
    for k, (i, j) in enumerate(edge_list):
        diff = positions[i] - positions[j]
        matrix[k, d * i : d * i + d] = diff
        matrix[k, d * j : d * j + d] = -diff
    return matrix


def rigidity(positions: np.ndarray, distances: np.ndarray, dims: int = 2) -> dict:
    """Whether the graph of ``distances`` is infinitesimally rigid at ``positions`` in
    ``dims`` dimensions (their first ``dims`` columns).

    It is when the rigidity matrix has rank d N - d (d + 1) / 2 (2N - 3 in the plane,
    3N - 6 in space): then, near the target, meeting every edge length fixes the shape
    up to rotation, translation and reflection (locally: far from it, another shape may
    fit the same lengths unless the graph is globally rigid).
    """
    edge_list = edges(distances)
    rank = int(np.linalg.matrix_rank(rigidity_matrix(np.asarray(positions)[:, :dims], edge_list)))
    required = dims * len(positions) - dims * (dims + 1) // 2
    return {"rank": rank, "required": required, "edges": len(edge_list), "rigid": rank >= required}


def validate_distances(adjacency: np.ndarray, distances: np.ndarray) -> None:
    """Check that the graph and its desired distances fit the undirected law: a
    symmetric graph where every agent has a neighbour, and a positive, symmetric
    distance on every edge.

    :raises ScenarioError: naming the field and the offending entry.
    """
    if distances.shape != adjacency.shape:
        raise ScenarioError(
            f"weights (desired distances) must have the adjacency's shape {adjacency.shape}, got {distances.shape}"
        )
    validate_undirected(adjacency, "formation law")
    for i in range(len(adjacency)):
        if not np.any(adjacency[i]):
            raise ScenarioError(f"agent {i} has no neighbour in the graph: it could never move in formation")
    for i, j in zip(*np.nonzero(adjacency), strict=False):
        d = distances[i, j]
        if not np.isfinite(d) or d <= 0:
            raise ScenarioError(
                f"weights[{i}][{j}] (desired distance of edge {i}-{j}) must be a positive number of metres, got {d}"
            )
        if distances[j, i] != d:
            raise ScenarioError(
                f"weights must be symmetric: weights[{i}][{j}] = {d} but weights[{j}][{i}] = {distances[j, i]}"
            )


def target_distances(scenario: Any) -> np.ndarray:
    """The desired distances of a scenario without any: its target's edge lengths.

    :raises ScenarioError: when it has no target either.
    """
    if scenario.target is None:
        raise ScenarioError("guidance.parameters.weights (desired distances) is missing, and there is no target")
    return distances_from_shape(scenario.adjacency, scenario.target[:, : scenario.model.dims])


def rigidity_line(rigid: dict, dims: int = 2) -> str:
    """What :func:`rigidity` found, in a sentence."""
    verdict = (
        "infinitesimally rigid: near the target, meeting every distance means reaching its shape"
        if rigid["rigid"]
        else "NOT infinitesimally rigid: robots can meet every distance and still stop in a distorted shape"
    )
    formula = "3N-6" if dims == 3 else "2N-3"
    rank = f"rank {rigid['rank']} of {rigid['required']} ({formula}) with {rigid['edges']} edges"
    return f"rigidity at the target: {rank}: {verdict}"

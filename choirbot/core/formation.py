"""Distance-based formation control: the law and its metrics, as plain numpy.

Positions are arrays of shape (N, d) (one row per robot, d = 2 or 3). The desired
distance matrix ``D`` has shape (N, N); ``D[i, j] > 0`` marks an edge of the graph.
Nothing here imports rclpy, so the math is tested and reused without ROS.
"""

from __future__ import annotations

import numpy as np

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


def edges(distances: np.ndarray) -> list[tuple[int, int]]:
    """The undirected edges (i < j) of a desired-distance matrix."""
    n = distances.shape[0]
    return [(i, j) for i in range(n) for j in range(i + 1, n) if distances[i, j] > 0]


def edge_errors(positions: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """``|x_i - x_j| - d_ij`` for every edge, in the order of :func:`edges` (m)."""
    pairs = edges(distances)
    i, j = np.array(pairs).T
    return np.linalg.norm(positions[i] - positions[j], axis=1) - distances[i, j]


def max_edge_error(positions: np.ndarray, distances: np.ndarray) -> float:
    """Largest absolute edge-length error (m)."""
    return float(np.max(np.abs(edge_errors(positions, distances))))


def min_pairwise_distance(positions: np.ndarray) -> float:
    """Smallest distance between any two robots (m)."""
    diff = positions[:, None, :] - positions[None, :, :]
    dist = np.linalg.norm(diff, axis=2)
    return float(np.min(dist[np.triu_indices(len(positions), k=1)]))


def procrustes_error(positions: np.ndarray, target: np.ndarray) -> float:
    """Shape error after the best rotation and translation of the target onto the team.

    Reflections are allowed too: a distance-based law cannot tell a shape from its
    mirror image. Returns the largest per-robot residual (m).
    """
    p = positions - positions.mean(axis=0)
    q = target - target.mean(axis=0)
    u, _, vt = np.linalg.svd(q.T @ p)
    aligned = q @ (u @ vt)
    return float(np.max(np.linalg.norm(aligned - p, axis=1)))


def align_target(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The target shape moved (rotation, reflection, translation) onto the team."""
    mean = positions.mean(axis=0)
    q = target - target.mean(axis=0)
    u, _, vt = np.linalg.svd(q.T @ (positions - mean))
    return q @ (u @ vt) + mean


def distances_from_shape(adjacency: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Desired distances of a target shape, on the edges of ``adjacency``."""
    diff = shape[:, None, :] - shape[None, :, :]
    return np.where(adjacency > 0, np.linalg.norm(diff, axis=2), 0.0)


def rigidity_matrix(positions: np.ndarray, edge_list: list[tuple[int, int]]) -> np.ndarray:
    """The rigidity matrix (E, 2N) of a planar framework: row (i, j) holds p_i - p_j at
    robot i's columns and p_j - p_i at robot j's."""
    n = len(positions)
    matrix = np.zeros((len(edge_list), 2 * n))
    for k, (i, j) in enumerate(edge_list):
        d = positions[i, :2] - positions[j, :2]
        matrix[k, 2 * i : 2 * i + 2] = d
        matrix[k, 2 * j : 2 * j + 2] = -d
    return matrix


def rigidity(positions: np.ndarray, distances: np.ndarray) -> dict:
    """Whether the graph of ``distances`` is infinitesimally rigid at ``positions`` (2-D).

    It is when the rigidity matrix has rank 2N - 3: then, near the target, meeting every
    edge length fixes the shape up to rotation, translation and reflection (locally:
    far from it, another shape may fit the same lengths unless the graph is globally
    rigid).
    """
    edge_list = edges(distances)
    rank = int(np.linalg.matrix_rank(rigidity_matrix(positions, edge_list)))
    required = 2 * len(positions) - 3
    return {"rank": rank, "required": required, "edges": len(edge_list), "rigid": rank >= required}


def polygon(n: int, side: float) -> np.ndarray:
    """The corners (n, 2) of a regular polygon with the given side (m), centred at the origin."""
    radius = side / (2 * np.sin(np.pi / n))
    angles = 2 * np.pi * np.arange(n) / n
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])


def grid(rows: int, cols: int, spacing: float) -> np.ndarray:
    """Points (rows * cols, 2) of a grid, row by row, centred at the origin."""
    r, c = np.divmod(np.arange(rows * cols), cols)
    return spacing * np.column_stack([c - (cols - 1) / 2, r - (rows - 1) / 2])


def henneberg_graph(n: int) -> np.ndarray:
    """Adjacency of a minimally rigid graph with degree at most 4: a triangle, then each
    robot k >= 3 tied to k-1 and k-2 (Henneberg steps of type I).

    It is infinitesimally rigid at any positions where no robot is collinear with its
    two predecessors, e.g. the corners of a convex polygon in order.
    """
    adjacency = np.zeros((n, n), dtype=int)
    for k in range(1, n):
        for j in (k - 1, k - 2):
            if j >= 0:
                adjacency[k, j] = adjacency[j, k] = 1
    return adjacency


def triangulated_grid_graph(rows: int, cols: int) -> np.ndarray:
    """Adjacency of a grid with its right, down and down-right links: triangles all over,
    so rigid, with degree at most 6."""
    n = rows * cols
    adjacency = np.zeros((n, n), dtype=int)
    for r in range(rows):
        for c in range(cols):
            i = r * cols + c
            for dr, dc in ((0, 1), (1, 0), (1, 1)):
                if r + dr < rows and c + dc < cols:
                    j = (r + dr) * cols + c + dc
                    adjacency[i, j] = adjacency[j, i] = 1
    return adjacency


def neighbors(adjacency: np.ndarray, agent_id: int) -> tuple[list[int], list[int]]:
    """In- and out-neighbours of one agent, as the seed's launch file defines them.

    ``adjacency[j, i] != 0`` means j sends to i (j is an in-neighbour of i).
    """
    in_neigh = np.nonzero(adjacency[:, agent_id])[0].tolist()
    out_neigh = np.nonzero(adjacency[agent_id, :])[0].tolist()
    return in_neigh, out_neigh


def validate_distances(adjacency: np.ndarray, distances: np.ndarray) -> None:
    """Check that the graph and its desired distances fit the undirected law.

    :raises ScenarioError: naming the field and the offending entry.
    """
    if adjacency.ndim != 2 or adjacency.shape[0] != adjacency.shape[1]:
        raise ScenarioError(f"adjacency must be a square matrix, got shape {adjacency.shape}")
    if distances.shape != adjacency.shape:
        raise ScenarioError(
            f"weights (desired distances) must have the adjacency's shape {adjacency.shape}, got {distances.shape}"
        )
    if not np.array_equal(adjacency, adjacency.T):
        i, j = np.argwhere(adjacency != adjacency.T)[0]
        raise ScenarioError(
            f"adjacency must be symmetric (the formation law needs an undirected graph): "
            f"adjacency[{i}][{j}] = {adjacency[i, j]} but adjacency[{j}][{i}] = {adjacency[j, i]}"
        )
    if np.any(np.diag(adjacency) != 0):
        i = int(np.nonzero(np.diag(adjacency))[0][0])
        raise ScenarioError(f"adjacency[{i}][{i}] must be 0: an agent is not its own neighbour")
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

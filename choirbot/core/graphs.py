"""Communication graphs as adjacency matrices, plain numpy.

``adjacency[j, i] != 0`` means agent j sends to agent i (j is an in-neighbour of i), as
the seed's launch file defines it; the builders here make undirected graphs (symmetric
matrices, zero diagonal). A time-varying graph is one of them with every edge up in a
round with some probability (:func:`active_in_neighbors`).
"""

from __future__ import annotations

import math

import numpy as np

from choirbot.errors import ScenarioError

#: Attempts at drawing a connected random graph before giving up.
RANDOM_GRAPH_ATTEMPTS = 1000


def neighbors(adjacency: np.ndarray, agent_id: int) -> tuple[list[int], list[int]]:
    """In- and out-neighbours of one agent (see the module docstring)."""
    in_neigh = np.nonzero(adjacency[:, agent_id])[0].tolist()
    out_neigh = np.nonzero(adjacency[agent_id, :])[0].tolist()
    return in_neigh, out_neigh


def edge_ends(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ends (i, j) of the undirected edges (i < j) of an adjacency or
    desired-distance matrix (entries > 0), as two arrays in the order of :func:`edges`."""
    return np.nonzero(np.triu(np.asarray(matrix) > 0, 1))


def edges(matrix: np.ndarray) -> list[tuple[int, int]]:
    """The undirected edges (i < j) of an adjacency or desired-distance matrix (entries > 0), row by row."""
    i, j = edge_ends(matrix)
    return list(zip(i.tolist(), j.tolist(), strict=True))


def edge_path(points: np.ndarray, adjacency: np.ndarray) -> np.ndarray:
    """The graph's edges between ``points`` (N, d) as one path for a plot: each edge's
    two ends, then a row of NaN (where a plotted line breaks)."""
    rows = [row for i, j in edges(adjacency) for row in (points[i], points[j], np.full(points.shape[1], np.nan))]
    return np.array(rows)


def _from_edges(n: int, pairs) -> np.ndarray:
    adjacency = np.zeros((n, n), dtype=int)
    for i, j in pairs:
        adjacency[i, j] = adjacency[j, i] = 1
    return adjacency


def ring(n: int) -> np.ndarray:
    """Each agent tied to the next and the previous one (a cycle; a path for n = 2)."""
    return _from_edges(n, [(k, (k + 1) % n) for k in range(n) if (k + 1) % n != k])


def complete(n: int) -> np.ndarray:
    """Every agent tied to every other."""
    return np.ones((n, n), dtype=int) - np.eye(n, dtype=int)


def is_connected(adjacency: np.ndarray) -> bool:
    """Whether every agent reaches every other, ignoring edge directions."""
    return not unreached((adjacency + adjacency.T) > 0, [0])


def unreached(adjacency: np.ndarray, sources: list[int]) -> list[int]:
    """The agents that no path along the graph's edges (j sends to i) leads to from
    any of ``sources``."""
    seen, frontier = set(sources), list(sources)
    while frontier:
        k = frontier.pop()
        for i in np.nonzero(adjacency[k])[0].tolist():
            if i not in seen:
                seen.add(i)
                frontier.append(i)
    return [i for i in range(adjacency.shape[0]) if i not in seen]


def diameter(adjacency: np.ndarray) -> int:
    """The most edges (j sends to i: ``adjacency[j, i]``) a message needs to go from
    any agent to any other, the longest of the shortest paths.

    :raises ValueError: when some agent cannot reach another.
    """
    n, longest = adjacency.shape[0], 0
    for source in range(n):
        hops, frontier = {source: 0}, [source]
        while frontier:
            k = frontier.pop(0)
            for i in np.nonzero(adjacency[k])[0].tolist():
                if i not in hops:
                    hops[i] = hops[k] + 1
                    frontier.append(i)
        if len(hops) < n:
            raise ValueError(f"agent {source} reaches no path to {sorted(set(range(n)) - set(hops))}")
        longest = max(longest, max(hops.values()))
    return longest


def random_connected(n: int, p: float, seed: int) -> np.ndarray:
    """A connected Erdos-Renyi graph: each edge present with probability ``p``, drawn
    again (same generator) until connected.

    :raises ScenarioError: when no draw of ``RANDOM_GRAPH_ATTEMPTS`` is connected.
    """
    if not 0 < p <= 1:
        raise ScenarioError(f"graph.random.p must be in (0, 1], got {p}")
    rng = np.random.default_rng(seed)
    upper = np.triu_indices(n, k=1)
    for _ in range(RANDOM_GRAPH_ATTEMPTS):
        present = rng.random(len(upper[0])) < p
        adjacency = _from_edges(n, zip(upper[0][present], upper[1][present], strict=True))
        if is_connected(adjacency):
            return adjacency
    raise ScenarioError(
        f"graph.random: no connected graph of N = {n} with p = {p} in {RANDOM_GRAPH_ATTEMPTS} draws "
        f"(seed {seed}): raise p"
    )


def henneberg_graph(n: int) -> np.ndarray:
    """Adjacency of a minimally rigid graph with degree at most 4: a triangle, then each
    robot k >= 3 tied to k-1 and k-2 (Henneberg steps of type I).

    It is infinitesimally rigid at any positions where no robot is collinear with its
    two predecessors, e.g. the corners of a convex polygon in order.
    """
    return _from_edges(n, [(k, j) for k in range(1, n) for j in (k - 1, k - 2) if j >= 0])


def triangulated_grid_graph(rows: int, cols: int) -> np.ndarray:
    """Adjacency of a grid with its right, down and down-right links: triangles all over,
    so rigid, with degree at most 6."""
    pairs = [
        (r * cols + c, (r + dr) * cols + c + dc)
        for r in range(rows)
        for c in range(cols)
        for dr, dc in ((0, 1), (1, 0), (1, 1))
        if r + dr < rows and c + dc < cols
    ]
    return _from_edges(rows * cols, pairs)


def validate_adjacency(adjacency: np.ndarray) -> None:
    """:raises ScenarioError: unless square, of 0s and 1s, with a zero diagonal."""
    if adjacency.ndim != 2 or adjacency.shape[0] != adjacency.shape[1]:
        raise ScenarioError(f"adjacency must be a square matrix, got shape {adjacency.shape}")
    if not np.isin(adjacency, (0, 1)).all():
        i, j = np.argwhere(~np.isin(adjacency, (0, 1)))[0]
        raise ScenarioError(f"adjacency entries must be 0 or 1, got adjacency[{i}][{j}] = {adjacency[i, j]}")
    if np.any(np.diag(adjacency) != 0):
        i = int(np.nonzero(np.diag(adjacency))[0][0])
        raise ScenarioError(f"adjacency[{i}][{i}] must be 0: an agent is not its own neighbour")


def validate_undirected(adjacency: np.ndarray, law: str) -> None:
    """:raises ScenarioError: unless the graph is undirected (a symmetric adjacency), as
    ``law`` needs it, naming the first entry without its twin."""
    if not np.array_equal(adjacency, adjacency.T):
        i, j = np.argwhere(adjacency != adjacency.T)[0]
        raise ScenarioError(
            f"adjacency must be symmetric (the {law} needs an undirected graph): "
            f"adjacency[{i}][{j}] = {adjacency[i, j]} but adjacency[{j}][{i}] = {adjacency[j, i]}"
        )


def edge_draws(agent_id: int, n: int, round_number: int, seed: int) -> np.ndarray:
    """One agent's draws for one round, one uniform number per agent id: the same
    numbers wherever and whenever they are computed, so runs repeat exactly."""
    return np.random.default_rng([seed, agent_id, round_number]).random(n)


def active_in_neighbors(
    agent_id: int, in_neighbors: list[int], n: int, round_number: int, probability: float, seed: int
) -> list[int]:
    """The in-neighbours whose edge is up this round, on a time-varying graph.

    Each round every agent draws which of its edges are up, each with ``probability``
    (ChoiRbot's containment example draws them per agent too); an edge counts only if
    both of its agents drew it up, so both sides agree without a word exchanged: each
    computes the other's draw (:func:`edge_draws`).
    """
    if probability >= 1.0:
        return list(in_neighbors)
    mine = edge_draws(agent_id, n, round_number, seed)
    return [
        j
        for j in in_neighbors
        if mine[j] < probability and edge_draws(j, n, round_number, seed)[agent_id] < probability
    ]


def draw_number(round_number: int, rate_hz: float, period_s: float) -> int:
    """Which draw of a time-varying graph's edges round ``round_number`` (at ``rate_hz``)
    falls in, the edges drawn again every ``period_s`` of sim time, as near as whole
    rounds come (halves up; at least one round): the same switching, to a round, at any
    guidance rate."""
    return round_number // max(1, math.floor(period_s * rate_hz + 0.5 + 1e-9))

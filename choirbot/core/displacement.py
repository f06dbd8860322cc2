"""Displacement-based formation control: the law and its metric, as plain numpy.

Each agent knows only its own place in the formation, t_i, and tells its neighbours
s_i = p_i - t_i; it moves by ``u_i = gain * sum_j (s_j - s_i)``, the consensus of
containment (:func:`choirbot.core.containment.containment_velocity`) on s. On a
connected undirected graph the s agree, exponentially, on their mean: the team takes
the formation's shape, translated, wherever it starts (no local minima, unlike the
distance-based law, and no rigidity needed). What a large team costs: a place per
agent, where a distance-based law's distances are an N x N matrix (Oh, Park and Ahn,
"A survey of multi-agent formation control", Automatica 2015, section 4).
"""

from __future__ import annotations

import numpy as np


def displacement_errors(positions: np.ndarray, targets: np.ndarray, ends: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``|(p_j - p_i) - (t_j - t_i)|`` for every edge (i, j) of ``ends`` (the graph's:
    :func:`~choirbot.core.graphs.edge_ends`), in their order (m): how far each edge is
    from the formation's."""
    i, j = ends
    d = positions.shape[1]
    relative = (positions[j] - positions[i]) - (targets[j, :d] - targets[i, :d])
    return np.linalg.norm(relative, axis=1)


def max_displacement_error(positions: np.ndarray, targets: np.ndarray, ends: tuple[np.ndarray, np.ndarray]) -> float:
    """The largest edge's error (m): zero when the team is the formation, translated."""
    return float(np.max(displacement_errors(positions, targets, ends)))

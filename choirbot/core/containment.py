"""Containment: followers gather inside the convex hull of still leaders, plain numpy.

ChoiRbot's containment example: leaders do not move; every follower moves towards its
active neighbours, ``u_i = gain * sum_j (p_j - p_i)``. On a graph where every follower
is reached from some leader (however the edges come and go, if they come back often
enough), each follower ends inside the hull of the leaders. The metric is how far the
farthest follower still is from that hull.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np


def containment_velocity(p_i: np.ndarray, neighbor_positions: Mapping[int, np.ndarray], gain: float) -> np.ndarray:
    """A follower's input: ``gain * sum_j (p_j - p_i)`` over the neighbours it hears
    this round (a leader's input is zero); shape of ``p_i``, m/s."""
    u = np.zeros_like(p_i, dtype=float)
    for p_j in neighbor_positions.values():
        u += np.asarray(p_j, dtype=float) - p_i
    return gain * u


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The corners of the convex hull of planar points (K, 2), counter-clockwise, with
    collinear points left out (Andrew's monotone chain): one row for a single point,
    two for points on a line."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float)[:, :2]})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(sequence: Iterable[tuple]) -> list[tuple]:
        chain: list[tuple] = []
        for p in sequence:
            while len(chain) >= 2 and cross(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = 0.0 if not ab.any() else float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def hull_distance(point: np.ndarray, hull: np.ndarray) -> float:
    """Distance (m) from a planar point to a convex hull (:func:`convex_hull`'s corners):
    0 inside or on it."""
    p = np.asarray(point, dtype=float)[:2]
    if len(hull) == 1:
        return float(np.linalg.norm(p - hull[0]))
    if len(hull) >= 3:
        edges = np.roll(hull, -1, axis=0) - hull
        to_p = p - hull
        if np.all(edges[:, 0] * to_p[:, 1] - edges[:, 1] * to_p[:, 0] >= 0):  # left of every edge
            return 0.0
    pairs = zip(hull, np.roll(hull, -1, axis=0), strict=True) if len(hull) >= 3 else [(hull[0], hull[1])]
    return min(_segment_distance(p, a, b) for a, b in pairs)


def hull_distances(positions: np.ndarray, leaders: list[int]) -> np.ndarray:
    """Every follower's distance to the hull of the leaders' positions, in id order (m)."""
    hull = convex_hull(positions[leaders])
    return np.array([hull_distance(p, hull) for i, p in enumerate(positions) if i not in leaders])


def max_hull_distance(positions: np.ndarray, leaders: list[int]) -> float:
    """The farthest follower's distance to the leaders' hull (m): the containment metric."""
    return float(np.max(hull_distances(positions, leaders)))

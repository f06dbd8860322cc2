"""Which robots are close: the pairs nearer than a distance, and the smallest distance
between two robots, for teams of any size.

A team of up to :data:`EVERY_PAIR_UP_TO` robots has every pair checked at once by
numpy; a larger one's candidates come from a k-d tree (every pair of a thousand robots,
at every step, was most of a large team's simulator), each then held to the same test.
scipy's k-d tree is imported only then: importing ``scipy.spatial`` was half of every
toolbox process's imports, a sixth of a second each. Up to that size every pair is the
faster of the two (6 robots: 13 us against 27 for the close pairs, 12 against 45 for
the smallest distance; 100 robots: 51 against 47, 271 against 94).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: Teams up to this size have every pair checked; larger ones, a k-d tree's candidates.
EVERY_PAIR_UP_TO = 48


@lru_cache(maxsize=4)
def _every_pair(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each pair of ``n`` robots, ``i < j``, in order: made once per team size, asked at every step."""
    i, j = np.triu_indices(n, 1)
    i.flags.writeable = j.flags.writeable = False  # shared by every call
    return i, j


def close_pairs(points: np.ndarray, distance: float) -> np.ndarray:
    """The pairs of ``points`` (rows; the first two columns are used) strictly nearer
    than ``distance`` in the plane, as index pairs ``(i, j)``, ``i < j``, sorted."""
    xy = np.asarray(points, dtype=float)[:, :2]
    n = len(xy)
    if n < 2:
        return np.zeros((0, 2), dtype=np.intp)
    if n <= EVERY_PAIR_UP_TO:
        i, j = _every_pair(n)
    else:
        from scipy.spatial import cKDTree

        pairs = cKDTree(xy).query_pairs(distance, output_type="ndarray")
        i, j = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))].T if len(pairs) else (np.zeros(0, np.intp),) * 2
    dx, dy = xy[i, 0] - xy[j, 0], xy[i, 1] - xy[j, 1]
    near = dx * dx + dy * dy < distance * distance
    return np.column_stack([i[near], j[near]])


def min_pairwise_distance(positions: np.ndarray) -> float:
    """Smallest distance between any two robots (m), in as many dimensions as
    ``positions`` has columns: over every pair, or from each robot's nearest other
    (a k-d tree's) in a large team; the distances numpy's norms either way."""
    positions = np.asarray(positions, dtype=float)
    if len(positions) <= EVERY_PAIR_UP_TO:
        i, j = _every_pair(len(positions))
    else:
        from scipy.spatial import cKDTree

        _, nearest = cKDTree(positions).query(positions, k=2)
        i, j = np.arange(len(positions)), nearest[:, 1]
    return float(np.min(np.linalg.norm(positions[i] - positions[j], axis=1)))

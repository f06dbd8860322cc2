"""Whether a flying team can land where it is. Plain numpy.

A team stopped mid-formation (an agent killed, a run cut short) can leave one flyer
above another; both landing straight down where they are puts one on the other.
"""

from __future__ import annotations

import numpy as np


def stacked(positions: np.ndarray, clearance: float, height: float) -> list[tuple[int, int, float]]:
    """Pairs of flyers (upper, lower, horizontal gap in m) less than ``clearance`` apart
    seen from above, the upper more than a body's ``height`` (m) above the lower, from
    their positions (N, 3): landing where they are, the upper comes down on the lower.
    (Two side by side, or both on the floor, are no such pair.)"""
    xy, z = positions[:, :2], positions[:, 2]
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    pairs = []
    for i, j in zip(*np.triu_indices(len(z), 1), strict=True):
        upper, lower = (i, j) if z[i] > z[j] else (j, i)
        if gaps[i, j] < clearance and z[upper] - z[lower] > height:
            pairs.append((int(upper), int(lower), float(gaps[i, j])))
    return pairs

"""Target shapes: the seed's hexagon, regular polygons and grids, as (N, 2) or (N, 3) arrays."""

from __future__ import annotations

import numpy as np


def hexagon_corners(side: float) -> np.ndarray:
    """The seed's hexagon corners (6, 3), in its order, centred at the origin:
    ``(-b, a), (0, 2a), (b, a), (b, -a), (0, -2a), (-b, -a)`` with a = side / 2, b = sqrt(3) a."""
    a = side / 2
    b = np.sqrt(3) * a
    return np.array([[-b, a, 0], [0, 2 * a, 0], [b, a, 0], [b, -a, 0], [0, -2 * a, 0], [-b, -a, 0]])


def polygon(n: int, side: float) -> np.ndarray:
    """The corners (n, 2) of a regular polygon with the given side (m), centred at the origin."""
    radius = side / (2 * np.sin(np.pi / n))
    angles = 2 * np.pi * np.arange(n) / n
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])


def grid(rows: int, cols: int, spacing: float) -> np.ndarray:
    """Points (rows * cols, 2) of a grid, row by row, centred at the origin."""
    r, c = np.divmod(np.arange(rows * cols), cols)
    return spacing * np.column_stack([c - (cols - 1) / 2, r - (rows - 1) / 2])

"""The seed's hexagon scenario, computed exactly as its launch file does."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ScenarioError
from .formation import neighbors, validate_distances
from .unicycle import BURGER_FOOTPRINT_RADIUS_M as FOOTPRINT_RADIUS_M


@dataclass
class FormationScenario:
    """Everything a formation run needs to know before it starts.

    Arrays have one row per robot; ``weights[i, j]`` is the desired distance d_ij (m,
    0 where i and j are not neighbours); ``initial_positions`` are (x, y, z) in metres.
    """

    adjacency: np.ndarray
    weights: np.ndarray
    initial_positions: np.ndarray
    target: np.ndarray
    initial_yaws: np.ndarray = field(default=None)  # type: ignore[assignment]
    gain: float = 0.1
    guidance_rate_hz: float = 100.0
    namespaces: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        n = self.adjacency.shape[0]
        if self.initial_yaws is None:
            self.initial_yaws = np.zeros(n)
        if not self.namespaces:
            self.namespaces = [f"agent_{i}" for i in range(n)]
        self.validate()

    @property
    def n(self) -> int:
        return int(self.adjacency.shape[0])

    def neighbors(self, agent_id: int) -> tuple[list[int], list[int]]:
        return neighbors(self.adjacency, agent_id)

    def validate(self) -> None:
        """:raises ScenarioError: naming the inconsistent field and value."""
        validate_distances(self.adjacency, self.weights)
        n = self.n
        for name in ("initial_positions", "target"):
            value = getattr(self, name)
            if value.shape[0] != n:
                raise ScenarioError(f"{name} has {value.shape[0]} rows but N = {n}")
        if len(self.namespaces) != n:
            raise ScenarioError(f"namespaces has {len(self.namespaces)} entries but N = {n}")
        if len(set(self.namespaces)) != n:
            dup = next(ns for ns in self.namespaces if self.namespaces.count(ns) > 1)
            raise ScenarioError(f"namespaces must be distinct: {dup!r} appears {self.namespaces.count(dup)} times")
        for name in ("initial_positions", "initial_yaws", "target"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ScenarioError(f"{name} must hold finite numbers, got {getattr(self, name).tolist()}")
        xy = self.initial_positions[:, :2]
        for i in range(n):
            for j in range(i + 1, n):
                gap = float(np.linalg.norm(xy[i] - xy[j]))
                if gap < 2 * FOOTPRINT_RADIUS_M:
                    raise ScenarioError(
                        f"initial_positions of {self.namespaces[i]} and {self.namespaces[j]} are {gap:.3f} m apart: "
                        f"robots would overlap (less than two footprint radii, {2 * FOOTPRINT_RADIUS_M} m)"
                    )
        for name in ("gain", "guidance_rate_hz"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ScenarioError(f"{name} must be positive, got {value}")


def hexagon_corners(side: float) -> np.ndarray:
    """The seed's hexagon corners (6, 3), in its order, centred at the origin."""
    a = side / 2
    b = np.sqrt(3) * a
    return np.array([[-b, a, 0], [0, 2 * a, 0], [b, a, 0], [b, -a, 0], [0, -2 * a, 0], [-b, -a, 0]])


def seed_hexagon(side: float = 3.0, seed: int = 1) -> FormationScenario:
    """The seed's flagship: six robots, hexagon sides and long diagonals as edges.

    Start positions are the corners perturbed by ``np.random.seed(seed);
    np.random.uniform(-L/3, L/3, (6, 3))``, as in the seed's launch file (z included,
    though a ground robot ignores it).
    """
    if not np.isfinite(side) or side <= 0:
        raise ScenarioError(f"L (hexagon side) must be a positive number of metres, got {side}")
    adjacency = np.array([[(i + j) % 2 for j in range(6)] for i in range(6)])
    L = side
    weights = np.array(
        [
            [0, L, 0, 2 * L, 0, L],
            [L, 0, L, 0, 2 * L, 0],
            [0, L, 0, L, 0, 2 * L],
            [2 * L, 0, L, 0, L, 0],
            [0, 2 * L, 0, L, 0, L],
            [L, 0, 2 * L, 0, L, 0],
        ],
        dtype=float,
    )
    corners = hexagon_corners(side)
    np.random.seed(seed)
    start = corners + np.random.uniform(-side / 3, side / 3, (6, 3))
    return FormationScenario(adjacency=adjacency, weights=weights, initial_positions=start, target=corners)

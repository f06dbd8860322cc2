"""The built-in scenarios, which need no file: the seed's flagship hexagon
(:func:`seed_hexagon`) and the generated formations of ``--robots N`` (:func:`team_scenario`).
"""

from __future__ import annotations

import numpy as np

from choirbot.core.robots import TURTLEBOT3_BURGER
from choirbot.core.scenario.parse import scenario_from_dict
from choirbot.core.scenario.spec import NodeSpec, Scenario
from choirbot.core.shapes import hexagon_corners
from choirbot.errors import ScenarioError

#: The law of the seed's flagship, and of ``--robots N`` teams.
FORMATION_LAW = "choirbot.guidance:FormationControlGuidance"


def seed_hexagon(side: float = 3.0, seed: int = 1) -> Scenario:
    """The seed's flagship: six robots, hexagon sides and long diagonals as edges.

    Start positions are the corners perturbed by ``np.random.seed(seed);
    np.random.uniform(-L/3, L/3, (6, 3))``, as in the seed's launch file (z included,
    though a ground robot ignores it). The desired distances are the seed's matrix.
    """
    if not np.isfinite(side) or side <= 0:
        raise ScenarioError(f"L (hexagon side) must be a positive number of metres, got {side}")
    adjacency = np.array([[(i + j) % 2 for j in range(6)] for i in range(6)])
    L = side
    weights = [
        [0, L, 0, 2 * L, 0, L],
        [L, 0, L, 0, 2 * L, 0],
        [0, L, 0, L, 0, 2 * L],
        [2 * L, 0, L, 0, L, 0],
        [0, 2 * L, 0, L, 0, L],
        [L, 0, 2 * L, 0, L, 0],
    ]
    corners = hexagon_corners(side)
    start = corners + np.random.RandomState(seed).uniform(-side / 3, side / 3, (6, 3))  # the launch file's draw
    guidance = NodeSpec(FORMATION_LAW, {"gain": 0.1, "weights": [[float(w) for w in row] for row in weights]})
    return Scenario(
        adjacency=adjacency, initial_positions=start, target=corners, guidance=guidance, name="hexagon",
        controller=NodeSpec(TURTLEBOT3_BURGER.default_controller),
    )  # fmt: skip


#: Teams of more robots than this run in the kinematic world, at a lower guidance rate
#: (measured: ``scripts/bench_formation.py``).
LARGE_TEAM = 24


def team_scenario(n: int, *, spacing: float = 2.0, seed: int = 1) -> Scenario:
    """A generated N-robot formation: a grid target as square as N allows (a regular
    polygon when N is prime), a rigid graph of bounded degree, starts perturbed by up to
    a quarter of the spacing. Large teams (N > ``LARGE_TEAM``) get the kinematic world
    and a 10 Hz guidance; smaller ones wheels and 100 Hz, as the seed."""
    if n < 3:
        raise ScenarioError(f"a formation needs at least 3 robots, got N = {n}")
    rows = max(r for r in range(1, int(np.sqrt(n)) + 1) if n % r == 0)
    if rows > 1:
        target: dict = {"grid": {"rows": rows, "cols": n // rows, "spacing": spacing}}
        name = f"grid{rows}x{n // rows}"
    else:
        target, name = {"polygon": {"n": n, "side": spacing}}, f"polygon{n}"
    large = n > LARGE_TEAM
    return scenario_from_dict(
        {
            "name": name,
            "target": target,
            "graph": "generated",
            "initial": {"perturbation": {"seed": seed, "amplitude_m": spacing / 4}},
            "guidance": {"class": FORMATION_LAW, "rate_hz": 10.0 if large else 100.0, "parameters": {"gain": 0.1}},
            "simulator_mode": "kinematic" if large else "dynamic",
            "duration_s": 120.0,
        }
    )

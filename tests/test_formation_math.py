"""The formation law, its metrics, rigidity and the seed hexagon, checked against hand-computed values."""

import re
from pathlib import Path

import numpy as np
import pytest

from choirbot.core.formation import (
    distances_from_shape,
    edge_errors,
    formation_velocity,
    max_edge_error,
    rigidity,
    team_velocities,
    validate_distances,
)
from choirbot.core.graphs import edges, henneberg_graph, triangulated_grid_graph
from choirbot.core.integrators import simulate_formation, unicycle_step
from choirbot.core.metrics import ConvergenceWatch, min_pairwise_distance, procrustes_error, summarize
from choirbot.core.scenario import seed_hexagon
from choirbot.core.shapes import grid, hexagon_corners, polygon
from choirbot.core.unicycle import create_si_to_uni_map
from choirbot.errors import ScenarioError
from choirbot.guidance import FormationControlGuidance

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"


def weights_and_gain(sc) -> tuple[np.ndarray, float]:
    return sc.parameter("weights"), sc.guidance.parameters["gain"]


def test_law_single_neighbour_by_hand():
    # x_j - x_i = (2, 0): |e|^2 = 4, d = 1 -> u = 0.1 * (4 - 1) * (2, 0) = (0.6, 0)
    u = formation_velocity(np.zeros(2), {1: np.array([2.0, 0.0])}, np.array([0.0, 1.0]), 0.1)
    np.testing.assert_allclose(u, [0.6, 0.0])


def test_law_sums_neighbours_and_vanishes_at_desired_distances():
    x = np.zeros(3)
    neigh = {1: np.array([0.0, 1.0, 0.0]), 2: np.array([3.0, 4.0, 0.0])}
    d = np.array([0.0, 2.0, 5.0])
    # neighbour 1: (1 - 4) * (0, 1, 0) = (0, -3, 0); neighbour 2: (25 - 25) * ... = 0
    np.testing.assert_allclose(formation_velocity(x, neigh, d, 1.0), [0.0, -3.0, 0.0])


def test_team_velocities_match_per_agent_law():
    sc = seed_hexagon()
    pos = sc.initial_positions[:, :2]
    weights, gain = weights_and_gain(sc)
    team = team_velocities(pos, weights, gain)
    for i in range(sc.n):
        in_neigh, _ = sc.neighbors(i)
        u = formation_velocity(pos[i], {j: pos[j] for j in in_neigh}, weights[i], gain)
        np.testing.assert_allclose(team[i], u)


def test_seed_hexagon_matches_the_seed_launch_file():
    sc = seed_hexagon(3.0, 1)
    a, b = 1.5, np.sqrt(3) * 1.5
    corners = np.array([[-b, a, 0], [0, 2 * a, 0], [b, a, 0], [b, -a, 0], [0, -2 * a, 0], [-b, -a, 0]])
    np.random.seed(1)
    np.testing.assert_allclose(sc.initial_positions, corners + np.random.uniform(-1, 1, (6, 3)))
    assert sc.adjacency[0].tolist() == [0, 1, 0, 1, 0, 1]
    assert sc.adjacency[1].tolist() == [1, 0, 1, 0, 1, 0]
    assert len(edges(sc.parameter("weights"))) == 9
    assert max_edge_error(corners, sc.parameter("weights")) == pytest.approx(0.0, abs=1e-12)
    assert sc.neighbors(0) == ([1, 3, 5], [1, 3, 5])


def test_edge_errors_and_min_distance():
    pos = np.array([[0.0, 0.0], [3.5, 0.0], [0.0, 4.0]])
    d = np.array([[0, 3, 0], [3, 0, 5], [0, 5, 0]], dtype=float)
    np.testing.assert_allclose(edge_errors(pos, d), [0.5, np.hypot(3.5, 4) - 5])
    assert min_pairwise_distance(pos) == pytest.approx(3.5)


def test_procrustes_ignores_rotation_translation_and_reflection():
    target = hexagon_corners(3.0)[:, :2]
    th = 0.7
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    moved = (target * [1, -1]) @ rot.T + [5.0, -2.0]
    assert procrustes_error(moved, target) == pytest.approx(0.0, abs=1e-9)
    distorted = moved.copy()
    distorted[0] += [0.3, 0.0]
    assert procrustes_error(distorted, target) > 0.1


@pytest.mark.parametrize(
    ("adjacency", "weights", "message"),
    [
        (np.array([[0, 1], [0, 0]]), np.array([[0, 1.0], [0, 0]]), "symmetric"),
        (np.array([[0, 1, 0], [1, 0, 0], [0, 0, 0]]), np.zeros((3, 3)), "agent 2 has no neighbour in the graph"),
        (np.array([[0, 1], [1, 0]]), np.array([[0, -1.0], [-1.0, 0]]), "weights[0][1]"),
        (np.array([[0, 1], [1, 0]]), np.zeros((3, 3)), "shape"),
    ],
)
def test_invalid_graphs_are_named(adjacency, weights, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        validate_distances(adjacency, weights)


def test_unicycle_step_is_exact_on_a_circle():
    pose = np.array([[1.0, 0.0, np.pi / 2]])
    out = unicycle_step(pose, np.array([[np.pi / 2, np.pi / 2]]), 1.0)  # quarter turn of radius 1
    np.testing.assert_allclose(out, [[0.0, 1.0, np.pi]], atol=1e-12)


def test_numpy_closed_loop_reaches_the_hexagon_edges():
    sc = seed_hexagon()
    poses = np.column_stack([sc.initial_positions[:, :2], sc.initial_yaws])
    traj = simulate_formation(poses, *weights_and_gain(sc), create_si_to_uni_map(), duration_sec=30.0)
    times = np.arange(len(traj)) * 0.01
    metrics = summarize(times, traj[:, :, :2], sc, FormationControlGuidance.convergence, tol=0.05, hold_sec=2.0)
    assert metrics["converged"]
    assert metrics["final_max_edge_error_m"] < 0.02
    assert 5.0 < metrics["convergence_time_s"] < 20.0
    assert metrics["min_pairwise_distance_m"] > 1.0


def test_convergence_watch_needs_the_error_held():
    watch = ConvergenceWatch(tol=0.1, hold_sec=1.0)
    assert not watch.update(0.0, 0.05)
    assert not watch.update(0.5, 0.2)  # went back above: start again
    assert not watch.update(1.0, 0.05)
    assert watch.update(2.0, 0.05)
    assert watch.since == 1.0


def test_seed_hexagon_is_not_rigid_and_one_short_diagonal_makes_it_rigid():
    sc = seed_hexagon()
    assert rigidity(sc.target, sc.parameter("weights")) == {"rank": 8, "required": 9, "edges": 9, "rigid": False}
    diagonal = sc.adjacency.copy()
    diagonal[1, 3] = diagonal[3, 1] = 1
    rigid = rigidity(sc.target, distances_from_shape(diagonal, sc.target))
    assert rigid == {"rank": 9, "required": 9, "edges": 10, "rigid": True}
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert rigidity(triangle, distances_from_shape(np.ones((3, 3)) - np.eye(3), triangle))["rigid"]


@pytest.mark.parametrize("n", [6, 24, 100])
def test_generated_polygon_teams_are_rigid_with_bounded_degree(n):
    target = polygon(n, 1.0)
    assert np.linalg.norm(target[1] - target[0]) == pytest.approx(1.0)
    adjacency = henneberg_graph(n)
    assert rigidity(target, distances_from_shape(adjacency, target)) == {
        "rank": 2 * n - 3, "required": 2 * n - 3, "edges": 2 * n - 3, "rigid": True,
    }  # fmt: skip
    assert adjacency.sum(axis=1).max() <= 4


def test_generated_grid_team_is_rigid_with_bounded_degree():
    target, adjacency = grid(10, 10, 1.0), triangulated_grid_graph(10, 10)
    assert rigidity(target, distances_from_shape(adjacency, target))["rigid"]
    assert adjacency.sum(axis=1).max() <= 6


def test_the_smallest_distance_is_that_of_the_nearest_pair_of_all():
    """Against every pair's distance, in the plane and in 3-D, with two robots at one point."""
    rng = np.random.default_rng(0)
    for n, d in ((2, 2), (7, 3), (300, 2), (300, 3)):
        points = rng.uniform(-5, 5, (n, d))
        every = min(float(np.linalg.norm(points[i] - points[j])) for i in range(n) for j in range(i + 1, n))
        assert min_pairwise_distance(points) == every
    assert min_pairwise_distance(np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]])) == 0.0

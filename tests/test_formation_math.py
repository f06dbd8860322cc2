"""The formation law, its metrics and the seed scenario, checked against hand-computed values."""

import re
from pathlib import Path

import numpy as np
import pytest

from choirbot.core.formation import (
    distances_from_shape,
    edge_errors,
    edges,
    formation_velocity,
    max_edge_error,
    min_pairwise_distance,
    procrustes_error,
    rigidity,
    team_velocities,
    validate_distances,
)
from choirbot.core.integrators import simulate_formation, unicycle_step
from choirbot.core.metrics import ConvergenceWatch, summarize
from choirbot.core.scenario import FormationScenario, hexagon_corners, load_scenario, save_scenario, seed_hexagon
from choirbot.core.unicycle import create_si_to_uni_map
from choirbot.errors import ScenarioError

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"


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
    team = team_velocities(pos, sc.weights, sc.gain)
    for i in range(sc.n):
        in_neigh, _ = sc.neighbors(i)
        u = formation_velocity(pos[i], {j: pos[j] for j in in_neigh}, sc.weights[i], sc.gain)
        np.testing.assert_allclose(team[i], u)


def test_seed_hexagon_matches_the_seed_launch_file():
    sc = seed_hexagon(3.0, 1)
    a, b = 1.5, np.sqrt(3) * 1.5
    corners = np.array([[-b, a, 0], [0, 2 * a, 0], [b, a, 0], [b, -a, 0], [0, -2 * a, 0], [-b, -a, 0]])
    np.random.seed(1)
    np.testing.assert_allclose(sc.initial_positions, corners + np.random.uniform(-1, 1, (6, 3)))
    assert sc.adjacency[0].tolist() == [0, 1, 0, 1, 0, 1]
    assert sc.adjacency[1].tolist() == [1, 0, 1, 0, 1, 0]
    assert len(edges(sc.weights)) == 9
    assert max_edge_error(corners, sc.weights) == pytest.approx(0.0, abs=1e-12)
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
        (np.ones((2, 3)), np.ones((2, 3)), "square"),
        (np.array([[0, 1], [0, 0]]), np.array([[0, 1.0], [0, 0]]), "symmetric"),
        (np.array([[1, 0], [0, 0]]), np.zeros((2, 2)), "adjacency[0][0]"),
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
    traj = simulate_formation(poses, sc.weights, sc.gain, create_si_to_uni_map(), duration_sec=30.0)
    times = np.arange(len(traj)) * 0.01
    metrics = summarize(times, traj[:, :, :2], sc.weights, sc.target, tol=0.05, hold_sec=2.0)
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


def hexagon(**changes):
    sc = seed_hexagon()
    fields = dict(adjacency=sc.adjacency, weights=sc.weights, initial_positions=sc.initial_positions, target=sc.target)
    fields.update(changes)
    return FormationScenario(**fields)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"adjacency": np.zeros((6, 6), dtype=int)}, "agent 0 has no neighbour in the graph"),
        ({"initial_positions": np.zeros((5, 3))}, "initial_positions has 5 rows but N = 6"),
        ({"initial_positions": hexagon_corners(0.1)}, "initial_positions of agent_0 and agent_1 are 0.100 m apart"),
        ({"initial_positions": np.full((6, 3), np.nan)}, "initial_positions must hold finite numbers"),
        ({"gain": 0.0}, "gain must be positive, got 0.0"),
        ({"guidance_rate_hz": -100.0}, "guidance_rate_hz must be positive, got -100.0"),
        ({"weights": np.zeros((6, 6))}, "weights[0][1] (desired distance of edge 0-1) must be a positive number"),
    ],
)
def test_invalid_scenarios_are_named(changes, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        hexagon(**changes)


def test_seed_hexagon_is_not_rigid_and_one_short_diagonal_makes_it_rigid():
    sc = seed_hexagon()
    assert rigidity(sc.target, sc.weights) == {"rank": 8, "required": 9, "edges": 9, "rigid": False}
    rigid = load_scenario(SCENARIOS / "hexagon_rigid.yaml")
    assert rigidity(rigid.target, rigid.weights) == {"rank": 9, "required": 9, "edges": 10, "rigid": True}
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert rigidity(triangle, distances_from_shape(np.ones((3, 3)) - np.eye(3), triangle))["rigid"]


def test_default_scenario_file_is_the_seed_hexagon():
    from_file = load_scenario(SCENARIOS / "hexagon.yaml")
    seed = seed_hexagon()
    np.testing.assert_array_equal(from_file.adjacency, seed.adjacency)
    np.testing.assert_allclose(from_file.weights, seed.weights, atol=1e-12)
    np.testing.assert_array_equal(from_file.initial_positions, seed.initial_positions)
    assert (from_file.gain, from_file.guidance_rate_hz, from_file.tolerance_m) == (0.1, 100.0, 0.05)
    other = load_scenario(SCENARIOS / "hexagon.yaml", side=4.0, seed=7)
    np.testing.assert_array_equal(other.initial_positions, seed_hexagon(4.0, 7).initial_positions)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "target: {hexagon: {side: 3.0}}\ngraph: {edges: [[0, 9]]}\ninitial: {perturbation: {seed: 1}}",
            "graph.edges entry [0, 9] must be two different agent ids in 0..5",
        ),
        (
            "target: {hexagon: {side: 3.0}}\ngraph: {adjacency: [[0, 1], [1, 0]]}\ninitial: {perturbation: {}}",
            "graph.adjacency must be 6 x 6 (N = 6), got shape (2, 2)",
        ),
        ("N: 5\ntarget: {hexagon: {side: 3.0}}", "N = 5 but target has 6 positions"),
        ("target: {hexagon: {side: -3}}", "target.hexagon.side (L) must be a positive number of metres, got -3.0"),
        (
            "target: {positions: [[0, 0], [1, 0]]}\ngraph: {edges: [[0, 1]]}\ndistances: [[0, 1], [0, 0]]\n"
            "initial: {positions: [[0, 0], [2, 0]]}",
            "weights must be symmetric: weights[0][1] = 1.0 but weights[1][0] = 0.0",
        ),
        (
            "target: {positions: [[0, 0], [1, 0]]}\ngraph: {adjacency: [[0, 1], [0, 0]]}\n"
            "initial: {positions: [[0, 0], [2, 0]]}",
            "adjacency must be symmetric (the formation law needs an undirected graph)",
        ),
        (
            "target: {positions: [[0, 0], [1, 0]]}\ngraph: {edges: [[0, 1]]}\ninitial: {positions: [[0, 0], [0.1, 0]]}",
            "initial_positions of agent_0 and agent_1 are 0.100 m apart",
        ),
        (
            "target: {hexagon: {side: 3.0}}\ngraph: {edges: [[0, 1]]}\ninitial: {perturbation: {}}\ngain: fast",
            "'gain' must be a number, got 'fast'",
        ),
        ("colour: red", "unknown field(s) ['colour']"),
        ("target: {hexagon: 3}", "'target' is malformed"),
        ("target: {hexagon: {side: 3.0}}\ngraph: {edges: 5}", "'graph' is malformed"),
        (
            "target: {hexagon: {side: 3.0}}\ngraph: {edges: [[0, 1]]}\ninitial: {perturbation: {seed: x}}",
            "'initial' is malformed",
        ),
    ],
)
def test_invalid_scenario_files_name_the_file_and_field(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: ")
    assert message in str(err.value)


def test_saved_scenario_reads_back_the_same(tmp_path):
    original = load_scenario(SCENARIOS / "hexagon_rigid.yaml", side=2.5, seed=3)
    again = load_scenario(save_scenario(original, tmp_path / "s.yaml"))
    for name in ("adjacency", "weights", "initial_positions", "initial_yaws", "target"):
        np.testing.assert_array_equal(getattr(again, name), getattr(original, name))
    assert (again.tolerance_m, again.name) == (0.02, "hexagon_rigid")


@pytest.mark.parametrize("n", [6, 24, 100])
def test_generated_polygon_teams_are_rigid_with_bounded_degree(n):
    from choirbot.core.formation import henneberg_graph, polygon

    target = polygon(n, 1.0)
    assert np.linalg.norm(target[1] - target[0]) == pytest.approx(1.0)
    adjacency = henneberg_graph(n)
    assert rigidity(target, distances_from_shape(adjacency, target)) == {
        "rank": 2 * n - 3, "required": 2 * n - 3, "edges": 2 * n - 3, "rigid": True,
    }  # fmt: skip
    assert adjacency.sum(axis=1).max() <= 4


def test_generated_grid_team_is_rigid_with_bounded_degree():
    from choirbot.core.formation import grid, triangulated_grid_graph

    target, adjacency = grid(10, 10, 1.0), triangulated_grid_graph(10, 10)
    assert rigidity(target, distances_from_shape(adjacency, target))["rigid"]
    assert adjacency.sum(axis=1).max() <= 6


def test_generated_team_scenario_files():
    for text, n in (
        (
            "target: {polygon: {n: 24, side: 1.0}}\ngraph: generated\n"
            "initial: {perturbation: {seed: 2, amplitude_m: 0.2}}",
            24,
        ),
        (
            "target: {grid: {rows: 10, cols: 10, spacing: 1.0}}\ngraph: generated\n"
            "initial: {perturbation: {seed: 3, amplitude_m: 0.2}}",
            100,
        ),
    ):
        sc = scenario_from_text(text)
        assert sc.n == n
        assert rigidity(sc.target, sc.weights)["rigid"]


def scenario_from_text(text):
    import yaml

    from choirbot.core.scenario import scenario_from_dict

    return scenario_from_dict(yaml.safe_load(text))

"""The examples' laws and metrics as plain numpy: containment, displacement formation,
bearing formation and leader-follower, against hand-computed values and closed loops integrated here; and
the bundled scenarios against the launch files they reproduce."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.bearing import (
    bearing_acceleration,
    bearing_errors,
    bearing_goal,
    bearing_laplacian,
    desired_bearings,
    projection,
)
from choirbot.core.containment import containment_velocity, convex_hull, hull_distance, max_hull_distance
from choirbot.core.displacement import displacement_errors, max_displacement_error
from choirbot.core.graphs import active_in_neighbors, draw_number, edge_ends, neighbors, unreached
from choirbot.core.leader_follower import leader_follower_errors, next_waypoint, waypoint_velocity
from choirbot.core.scenario import load_scenario, scenario_from_dict
from choirbot.errors import ScenarioError
from choirbot.runner.laws import resolve_law

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"
SQUARE = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
#: bearingformationcontrol.launch.py's graph
BEARING_GRAPH = np.array([[0, 1, 0, 1], [1, 0, 1, 1], [0, 1, 0, 1], [1, 1, 1, 0]])


# --- containment


def test_containment_velocity_pulls_towards_the_neighbours_heard():
    u = containment_velocity(np.zeros(3), {1: np.array([2.0, 0.0, 0.0]), 4: np.array([0.0, -1.0, 0.0])}, 0.1)
    np.testing.assert_allclose(u, [0.2, -0.1, 0.0])
    assert not containment_velocity(np.ones(3), {}, 0.1).any()  # nobody heard: stay


def test_hull_keeps_corners_counter_clockwise_and_drops_inner_and_collinear_points():
    points = np.array([[0, 0], [2, 0], [1, 0], [2, 2], [0, 2], [1, 1], [0, 1]], dtype=float)
    np.testing.assert_array_equal(convex_hull(points), [[0, 0], [2, 0], [2, 2], [0, 2]])
    np.testing.assert_array_equal(convex_hull(np.array([[1.0, 1.0], [1.0, 1.0]])), [[1, 1]])
    np.testing.assert_array_equal(convex_hull(np.array([[0, 0], [1, 1], [2, 2.0]])), [[0, 0], [2, 2]])


@pytest.mark.parametrize(
    ("point", "distance"),
    [((1, 1), 0.0), ((2, 1), 0.0), ((3, 1), 1.0), ((-1, -1), np.sqrt(2)), ((1, 5), 3.0)],
)
def test_hull_distance_is_zero_inside_and_to_the_nearest_edge_or_corner_outside(point, distance):
    square = convex_hull(np.array([[0, 0], [2, 0], [2, 2], [0, 2.0]]))
    assert hull_distance(np.array(point, dtype=float), square) == pytest.approx(distance)


def test_hull_distance_of_one_or_two_leaders_is_to_a_point_or_a_segment():
    assert hull_distance(np.array([3.0, 4.0]), convex_hull(np.zeros((1, 2)))) == pytest.approx(5.0)
    segment = convex_hull(np.array([[0.0, 0.0], [2.0, 0.0]]))
    assert hull_distance(np.array([1.0, 0.5]), segment) == pytest.approx(0.5)
    assert hull_distance(np.array([3.0, 0.0]), segment) == pytest.approx(1.0)


def test_containment_closed_loop_on_the_time_varying_graph_ends_inside_the_hull():
    scenario = load_scenario(SCENARIOS / "containment.yaml")
    x, n = scenario.initial_positions[:, :2].copy(), scenario.n
    assert max_hull_distance(x, scenario.leaders) > 1.0
    for k in range(1500):  # 15 s at 100 Hz
        u = np.zeros_like(x)
        for i in scenario.followers:
            draw = draw_number(k, 100.0, scenario.edge_period_s)  # as the nodes draw them
            up = active_in_neighbors(i, neighbors(scenario.adjacency, i)[0], n, draw, 0.8, scenario.edge_seed)
            u[i] = containment_velocity(x[i], {j: x[j] for j in up}, 0.1)
        x += 0.01 * u
    assert max_hull_distance(x, scenario.leaders) < 0.05
    np.testing.assert_array_equal(x[scenario.leaders], scenario.initial_positions[scenario.leaders, :2])


def test_unreached_follows_edges_from_the_sources():
    path = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]])  # 0 -> 1 -> 2, 3 alone
    assert unreached(path, [0]) == [3]
    assert unreached(path, [1]) == [0, 3]


def launch_file_containment_draws(n: int = 6, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """containment.launch.py: disropt's binomial_random_graph(N, p=0.2, seed), then the
    start positions from the same global generator (written again from its description)."""
    np.random.seed(seed)
    while True:
        draw = np.random.binomial(1, 0.2, (n, n))
        adjacency = (np.logical_or(draw, draw.T) & ~np.eye(n, dtype=bool)).astype(int)
        reach = np.linalg.matrix_power(np.eye(n) + adjacency, n)
        if np.all(reach > 0) and np.all(adjacency.sum(axis=0) > 0):
            break
    return adjacency, np.random.randint(-3, 3, (n, 2))


def test_containment_scenario_is_the_launch_files_draw():
    adjacency, start = launch_file_containment_draws()
    scenario = load_scenario(SCENARIOS / "containment.yaml")
    np.testing.assert_array_equal(scenario.adjacency, adjacency)
    np.testing.assert_array_equal(scenario.initial_positions[:, :2], start)
    assert scenario.leaders == [0, 1, 2]  # i < N/2
    assert (scenario.edge_probability, scenario.robot, scenario.rate_hz) == (0.8, "single_integrator", 100.0)


# --- displacement formation


def test_the_displacement_law_takes_a_connected_team_to_its_formation_moved_by_the_mean_offset():
    """Closed form: on an undirected connected graph the consensus keeps the mean of
    s = p - t and drives every s to it, so the team ends at t + mean(s0) (the law per
    agent, as each guidance computes it, integrated here: Euler steps of 0.05 s)."""
    doc = yaml.safe_load((SCENARIOS / "large_team.yaml").read_text())
    doc["target"]["grid"].update(rows=5, cols=6)  # large_team.yaml's, smaller
    scenario = scenario_from_dict(doc)
    resolve_law(scenario)
    n, target, adjacency = scenario.n, scenario.target, scenario.adjacency
    assert n == 30 and not unreached(adjacency, [0])
    p = target + np.random.default_rng(3).uniform(-0.5, 0.5, target.shape) * [1, 1, 0]
    mean_offset = (p - target).mean(axis=0)
    assert max_displacement_error(p, target, edge_ends(adjacency)) > 0.3
    for _ in range(2000):  # 100 s
        s = p - target
        p = p + 0.05 * np.array([containment_velocity(s[i], {j: s[j] for j in neighbors(adjacency, i)[0]}, 0.5)
                                 for i in range(n)])  # fmt: skip
    np.testing.assert_allclose(p, target + mean_offset, atol=1e-6)
    assert max_displacement_error(p, target, edge_ends(adjacency)) < 1e-6


def test_displacement_errors_are_zero_for_the_formation_anywhere_and_measure_each_edge():
    target = SQUARE
    adjacency = np.array([[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0]])
    np.testing.assert_allclose(displacement_errors(target[:, :2] + [5.0, -2.0], target, edge_ends(adjacency)), 0.0)
    moved = target[:, :2].copy()
    moved[2] += [0.3, 0.4]  # agent 2 half a metre off: its two edges are
    np.testing.assert_allclose(displacement_errors(moved, target, edge_ends(adjacency)), [0.0, 0.0, 0.5, 0.5])


def test_the_displacement_law_without_a_formation_is_refused():
    doc = yaml.safe_load((SCENARIOS / "large_team.yaml").read_text())
    del doc["target"], doc["initial"]
    doc.update(graph="ring", initial={"positions": [[0, 0], [2, 0], [2, 2], [0, 2]]})
    with pytest.raises(ScenarioError, match="the displacement law needs the formation: give a target"):
        resolve_law(scenario_from_dict(doc))


# --- bearing formation


def test_bearings_are_unit_and_only_on_edges():
    g = desired_bearings(SQUARE, BEARING_GRAPH)
    np.testing.assert_allclose(g[0, 1], [1, 0, 0])
    np.testing.assert_allclose(g[1, 3], [-1 / np.sqrt(2), 1 / np.sqrt(2), 0])
    assert not g[0, 2].any() and not g[0, 0].any()
    with pytest.raises(ScenarioError, match="target positions of neighbours 1 and 0 coincide"):
        desired_bearings(np.zeros((2, 3)), np.array([[0, 1], [1, 0]]))


def test_projection_kills_its_bearing_and_keeps_the_rest():
    g = np.array([0.6, 0.8, 0.0])
    p = projection(g)
    np.testing.assert_allclose(p @ g, 0, atol=1e-12)
    np.testing.assert_allclose(p @ p, p)
    np.testing.assert_allclose(p @ [0.8, -0.6, 0.0], [0.8, -0.6, 0.0])


def test_bearing_laplacian_ignores_translation_and_scale_of_the_target():
    laplacian = bearing_laplacian(desired_bearings(SQUARE, BEARING_GRAPH))
    np.testing.assert_allclose(laplacian @ SQUARE.ravel(), 0, atol=1e-12)  # scale
    np.testing.assert_allclose(laplacian @ np.tile([3.0, -2.0, 1.0], 4), 0, atol=1e-12)  # translation
    rotated = SQUARE @ np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]).T
    assert np.linalg.norm(laplacian @ rotated.ravel()) > 1  # a rotation changes the bearings


def test_bearing_goal_is_the_square_the_leaders_fix():
    g = desired_bearings(SQUARE, BEARING_GRAPH)[:, :, :2]
    goal = bearing_goal(g, [0, 1], np.array([[1.0, 0.0], [2.0, 0.0]]))
    np.testing.assert_allclose(goal, [[1, 0], [2, 0], [2, 1], [1, 1]], atol=1e-12)  # half the square


def test_bearing_goal_refuses_a_follower_the_bearings_leave_free():
    chain = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]])  # 2 hears only 1: free along their bearing
    g = desired_bearings(SQUARE[:3], chain)[:, :, :2]
    with pytest.raises(ScenarioError, match=r"do not fix where the followers \[2\] end"):
        bearing_goal(g, [0, 1], np.array([[0.0, 0.0], [1.0, 0.0]]))


def test_bearing_acceleration_by_hand():
    # g_01 = (1, 0): P keeps only y. Errors p_0 - p_1 = (-1, 0.5), v_0 - v_1 = (0, 0.2).
    g = np.zeros((2, 3))
    g[1] = [1, 0, 0]
    u = bearing_acceleration(
        np.array([0.0, 0.5, 0.0]), np.array([0.0, 0.2, 0.0]), {1: (np.array([1.0, 0, 0]), np.zeros(3))}, g, 1.0, 5.0
    )
    np.testing.assert_allclose(u, [0.0, -(0.5 + 5 * 0.2), 0.0])


def test_bearing_closed_loop_of_double_integrators_reaches_the_goal():
    scenario = load_scenario(SCENARIOS / "bearing_formation.yaml")
    g, leaders = desired_bearings(scenario.target, scenario.adjacency), scenario.leaders
    p, v = scenario.initial_positions.copy(), np.zeros((scenario.n, 3))
    assert bearing_errors(p[:, :2], g, leaders).max() > 0.5
    for _ in range(2000):  # 20 s at 100 Hz
        a = np.zeros_like(p)
        for i in scenario.followers:
            heard = {j: (p[j], v[j]) for j in neighbors(scenario.adjacency, i)[0]}
            a[i] = bearing_acceleration(p[i], v[i], heard, g[i], 1.0, 5.0)
        p, v = p + 0.01 * v + 0.5e-4 * a, v + 0.01 * a
    assert bearing_errors(p[:, :2], g, leaders).max() < 0.05


def test_bearing_scenario_is_the_launch_files_start():
    np.random.seed(3)  # bearingformationcontrol.launch.py
    followers = 2.0 * np.random.rand(2, 2)
    scenario = load_scenario(SCENARIOS / "bearing_formation.yaml")
    np.testing.assert_array_equal(scenario.initial_positions[:, :2], [[1, 0], [2, 0], *followers])
    np.testing.assert_array_equal(scenario.adjacency, BEARING_GRAPH)
    np.testing.assert_array_equal(scenario.target, SQUARE)
    assert scenario.leaders == [0, 1] and scenario.robot == "double_integrator"


def test_bearing_parameters_are_computed_from_the_target():
    scenario = load_scenario(SCENARIOS / "bearing_formation.yaml")
    resolve_law(scenario)
    np.testing.assert_allclose(scenario.parameter("bearings"), desired_bearings(SQUARE, BEARING_GRAPH))


# --- leader-follower


def test_waypoint_velocity_is_proportional_then_saturated():
    np.testing.assert_allclose(waypoint_velocity(np.zeros(2), np.array([0.1, 0.0]), 0.8, 0.2), [0.08, 0.0])
    np.testing.assert_allclose(waypoint_velocity(np.zeros(2), np.array([3.0, 4.0]), 0.8, 0.2), [0.12, 0.16])


def test_next_waypoint_advances_when_close_and_keeps_the_last():
    waypoints = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert next_waypoint(0, np.array([0.5, 0.0]), waypoints, 0.1) == 0
    assert next_waypoint(0, np.array([0.05, 0.0]), waypoints, 0.1) == 1
    assert next_waypoint(1, np.array([1.0, 0.0]), waypoints, 0.1) == 1


def test_leader_follower_errors_hold_the_edges_and_the_leaders_arrival():
    positions = np.array([[0.0, 0.0], [0.7, 0.0]])
    distances = np.array([[0.0, 0.6], [0.6, 0.0]])
    np.testing.assert_allclose(leader_follower_errors(positions, distances, 0, np.array([0.0, 2.0])), [0.1, 2.0])


def test_laws_refuse_scenarios_they_cannot_run(tmp_path):
    doc = (SCENARIOS / "containment.yaml").read_text()
    (tmp_path / "none.yaml").write_text(doc.replace("leaders: [0, 1, 2]", "leaders: []"))
    with pytest.raises(ScenarioError, match="containment needs the ids of its leaders"):
        resolve_law(load_scenario(tmp_path / "none.yaml"))
    cut = doc.replace("- [0, 0, 0, 0, 1, 0]", "- [0, 0, 0, 0, 0, 0]")  # no edge 1-4 ...
    cut = cut.replace("- [0, 1, 0, 0, 0, 1]", "- [0, 0, 0, 0, 0, 1]")  # ... either way
    (tmp_path / "cut.yaml").write_text(cut.replace("leaders: [0, 1, 2]", "leaders: [1]"))  # 1 alone
    with pytest.raises(ScenarioError, match=r"followers \[0, 2, 3, 4, 5\] hear no leader"):
        resolve_law(load_scenario(tmp_path / "cut.yaml"))
    doc = (SCENARIOS / "bearing_formation.yaml").read_text()
    (tmp_path / "si.yaml").write_text(doc.replace("robot: double_integrator", "robot: single_integrator"))
    with pytest.raises(ScenarioError, match="its input is acceleration, but a single_integrator takes velocity"):
        resolve_law(load_scenario(tmp_path / "si.yaml"))
    (tmp_path / "di.yaml").write_text(
        (SCENARIOS / "containment.yaml").read_text().replace("robot: single_integrator", "robot: double_integrator")
    )
    with pytest.raises(ScenarioError, match="its input is velocity, but a double_integrator takes acceleration"):
        resolve_law(load_scenario(tmp_path / "di.yaml"))
    doc = (SCENARIOS / "leader_follower.yaml").read_text()
    (tmp_path / "two.yaml").write_text(doc.replace("leaders: [0]", "leaders: [0, 1]"))
    with pytest.raises(ScenarioError, match=r"leaders must name the one leader \(leaders: \[0\]\), got \[0, 1\]"):
        resolve_law(load_scenario(tmp_path / "two.yaml"))


@pytest.mark.parametrize(
    ("leaders", "message"),
    [("[7]", r"leaders holds \[7\], not agent ids \(0..5\)"), ("[1, 1]", "leaders lists an agent twice"),
     ("[0, 1, 2, 3, 4, 5]", "a team needs a follower"), ("3", "leaders must be a list of agent ids")],
)  # fmt: skip
def test_bad_leaders_are_named(tmp_path, leaders, message):
    doc = (SCENARIOS / "containment.yaml").read_text().replace("leaders: [0, 1, 2]", f"leaders: {leaders}")
    (tmp_path / "bad.yaml").write_text(doc)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(tmp_path / "bad.yaml")


def bearing_scenario(tmp_path, bearings: np.ndarray):
    doc = (SCENARIOS / "bearing_formation.yaml").read_text()
    rows = "\n".join(f"      - {[[float(x) for x in row] for row in agent]}" for agent in bearings)
    (tmp_path / "b.yaml").write_text(doc.replace("  parameters:\n", f"  parameters:\n    bearings:\n{rows}\n"))
    return load_scenario(tmp_path / "b.yaml")


def test_given_bearings_must_be_planar_unit_opposite_and_on_edges_only(tmp_path):
    good = desired_bearings(SQUARE, BEARING_GRAPH)
    resolve_law(bearing_scenario(tmp_path, good))  # as the toolbox computes them: accepted
    stray = good.copy()
    stray[0, 2] = [0, 1, 0]
    tilted = good.copy()
    tilted[0, 1] = [0.6, 0, 0.8]
    lopsided = good.copy()
    lopsided[1, 0] = [0, 1, 0]
    for bearings, message in [
        (stray, r"bearings\[0\]\[2\] must be zero: 0 does not hear 2"),
        (tilted, r"bearings\[0\]\[1\] \(from 0 to its neighbour 1\) must be a planar unit vector"),
        (lopsided, r"bearings\[1\]\[0\] must be the opposite of bearings\[0\]\[1\]"),
    ]:
        with pytest.raises(ScenarioError, match=message):
            resolve_law(bearing_scenario(tmp_path, bearings))
    with pytest.raises(ScenarioError, match=r"bearings\[0\] must hold 4 rows \(N = 4, one per agent\), got 3"):
        resolve_law(bearing_scenario(tmp_path, good[:, :3]))


def test_the_bearing_law_refuses_a_directed_graph(tmp_path):
    doc = (SCENARIOS / "bearing_formation.yaml").read_text().replace("- [0, 1, 0, 1]", "- [0, 0, 0, 1]", 1)
    (tmp_path / "directed.yaml").write_text(doc)
    with pytest.raises(ScenarioError, match=r"\(the bearing law needs an undirected graph\): adjacency\[0\]\[1\] = 0"):
        resolve_law(load_scenario(tmp_path / "directed.yaml"))

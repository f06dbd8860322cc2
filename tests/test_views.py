"""What every view draws (choirbot.core.view), and the RViz markers it becomes, over DDS."""

from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from conftest import spin_until
from std_msgs.msg import Float64
from visualization_msgs.msg import MarkerArray

from choirbot.core.scenario import load_scenario
from choirbot.core.view import FAR, GOOD, NEUTRAL, error_colours, team_view
from choirbot.runner.laws import resolve_law
from choirbot.runner.plan import FLAGSHIP
from choirbot.viz.gui import scene_of
from choirbot.viz.markers import MARKERS_TOPIC, METRIC_TOPIC, MarkerPublisher, team_markers

SCENARIOS = Path(FLAGSHIP).parent


def flagship_view(at_target: bool = False, t: float = 0.0):
    scenario = load_scenario(FLAGSHIP)
    positions = scenario.target[:, :2] + [10.0, -4.0] if at_target else scenario.initial_positions[:, :2]
    states = np.column_stack([positions, scenario.initial_yaws])
    return team_view(t, states, scenario, resolve_law(scenario).convergence, 0.05)


def test_edges_are_green_at_the_target_and_red_far_from_it():
    start, done = flagship_view(), flagship_view(at_target=True)
    assert len(start.edges) == 9 and start.metric == pytest.approx(np.abs(start.edge_errors).max())
    np.testing.assert_allclose(done.edge_errors, 0.0, atol=1e-12)  # shape, not place, is what counts
    assert set(done.edge_colours()) == {tuple(GOOD)}
    assert max(start.edge_colours(), key=lambda c: c[0]) == tuple(FAR)  # the worst edge, 1.46 m off
    np.testing.assert_allclose(done.target, done.positions, atol=1e-9)  # the target moved onto the team
    nan, half = error_colours(np.array([float("nan"), 0.25]), 0.05)
    assert tuple(nan) == tuple(FAR)
    assert tuple(half) == pytest.approx(tuple((GOOD + FAR) / 2))  # half way to red


@pytest.mark.parametrize("example", ["containment", "bearing_formation"])
def test_a_law_with_a_goal_of_its_own_draws_grey_edges_and_its_goal(example):
    """Containment has no target; a bearing formation's target sets directions, not lengths."""
    scenario = load_scenario(SCENARIOS / f"{example}.yaml")
    law = resolve_law(scenario)
    states = np.column_stack([scenario.initial_positions[:, :2], scenario.initial_yaws])
    view = team_view(1.0, states, scenario, law.convergence, 0.05)
    assert view.edge_errors is None and set(view.edge_colours()) == {NEUTRAL}
    np.testing.assert_array_equal(view.target, law.convergence.goal(states[:, :2], scenario))
    assert view.metric_name == law.convergence.name


def test_markers_carry_the_view_and_the_window_reads_them_back():
    view = flagship_view(t=3.25)
    msg = team_markers(view, Time(sec=3, nanosec=250_000_000))
    scene = scene_of(msg)
    np.testing.assert_allclose([r[:2] for r in scene.robots], view.positions)
    np.testing.assert_allclose([r[3] for r in scene.robots], view.yaws, atol=1e-12)
    assert len(scene.segments) == len(view.edges)
    np.testing.assert_allclose([s[2] for s in scene.segments], view.edge_colours(), atol=1e-6)
    np.testing.assert_allclose(np.array(scene.targets)[:, :2], view.target)
    assert scene.caption == f"t =   3.2 s   max edge error {view.metric:.3f} m (tol 0.05 m)"


def test_a_flying_team_is_drawn_in_3d_at_its_heights():
    """The octahedron's flyers and its target, moved onto them in 3-D: every view's
    markers at the flyers' heights, the edges between them, the target's points too."""
    scenario = load_scenario(SCENARIOS / "octahedron.yaml")
    law = resolve_law(scenario)
    flying = scenario.target + np.array([0.3, -0.2, 1.0])
    states = np.zeros((6, 7))
    states[:, [0, 1, 5]] = flying  # x, y, z
    view = team_view(2.0, states, scenario, law.convergence, 0.05)
    np.testing.assert_allclose(view.positions_3d, flying)
    np.testing.assert_allclose(view.target_points_3d, flying, atol=1e-9)  # the target moved onto the team in 3-D
    np.testing.assert_allclose(view.edge_errors, 0.0, atol=1e-9)
    scene = scene_of(team_markers(view, Time(sec=2)))
    np.testing.assert_allclose([r[:3] for r in scene.robots], flying)
    np.testing.assert_allclose(scene.targets, flying, atol=1e-9)
    i, j = view.edges[0]
    np.testing.assert_allclose(scene.segments[0][:2], (flying[i], flying[j]))
    ground = flagship_view()  # a team in the plane: above the floor by the markers' lift
    assert ground.heights is None and {r[2] for r in scene_of(team_markers(ground, Time())).robots} == {0.05}


def test_nothing_is_published_until_somebody_subscribes(context, executor):
    from choirbot.ros.node import LeanNode

    node = LeanNode("views", context=context)
    listener = LeanNode("listener", context=context)
    executor.add_node(node)
    executor.add_node(listener)
    publisher = MarkerPublisher(node)
    view = flagship_view(t=2.0)
    assert not publisher.wanted
    publisher.publish(view)
    assert publisher.published == {MARKERS_TOPIC: 0, METRIC_TOPIC: 0}
    got: dict = {}
    listener.create_subscription(MarkerArray, MARKERS_TOPIC, lambda m: got.setdefault("markers", m), 10)
    listener.create_subscription(Float64, METRIC_TOPIC, lambda m: got.setdefault("metric", m), 10)
    spin_until(executor, lambda: publisher.wanted and publisher.metric.get_subscription_count(), 10, "discovery")
    spin_until(executor, lambda: publisher.publish(view) or len(got) == 2, 10, "the markers and the metric")
    assert got["metric"].data == view.metric
    robots = [m for m in got["markers"].markers if m.ns == "robots"]
    assert len(robots) == 6 and robots[0].header.frame_id == "world"
    assert (robots[0].header.stamp.sec, robots[0].header.stamp.nanosec) == (2, 0)
    assert publisher.published[MARKERS_TOPIC] >= 1


def test_a_large_team_s_series_are_drawn_as_their_spread_a_small_one_s_a_line_each():
    """A few robots' speeds: a line each, named; a thousand's: their range, median and
    largest at each time, three artists and their legend, not a thousand lines."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from choirbot.viz.plots import SPREAD_OVER, draw_lines

    t = np.linspace(0.0, 1.0, 11)
    for k in (3, 1000):
        values = np.random.default_rng(k).uniform(0, 1, (len(t), k))
        ax = Figure().add_subplot()
        draw_lines(ax, t, values, [f"agent {i}" for i in range(k)])
        labels = ax.get_legend_handles_labels()[1]
        if k <= SPREAD_OVER:
            assert len(ax.lines) == k and labels == ["agent 0", "agent 1", "agent 2"]
            continue
        assert labels == ["range of the 1000", "median", "largest"] and len(ax.lines) == 2
        median, largest = (line.get_ydata() for line in ax.lines)
        np.testing.assert_array_equal(median, np.median(values, axis=1))
        np.testing.assert_array_equal(largest, values.max(axis=1))

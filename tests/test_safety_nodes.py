"""The safety filter node on real DDS: end to end through the runner (the swap, with
and without it; the flagship with it, unchanged; double integrators with a process
per node), and in timer mode beside a
free-running simulator (two robots driven at each other pass apart; a filter that
senses nothing stops its robot)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import spin_until
from test_run_formation import flagship_end

from choirbot.core.naming import agent_index, agent_namespace
from choirbot.ros.qos import TEAM_QOS
from choirbot.runner import run

ROOT = Path(__file__).resolve().parents[1]
SWAP = ROOT / "choirbot_examples" / "scenarios" / "swap.yaml"


@pytest.mark.slow
def test_swap_with_safety_passes_without_contact_and_without_it_collides(tmp_path):
    """Eight TurtleBot3s cross through the centre: filtered, no pybullet contact, every
    pair at least the safety distance (less 1 cm) apart, each robot at its goal after
    the keep-right rule broke the deadlock; unfiltered, robots touch."""
    result = run(SWAP, out=tmp_path / "on", plots=False)
    assert result.succeeded, result.end_reason
    metrics = result.metrics
    safety = metrics["safety"]
    assert safety["contacts"] == {"steps": 0, "pair_steps": 0, "pairs": 0}
    assert metrics["min_pairwise_distance_m"] >= safety["filter"]["distance_m"] - 0.01
    assert metrics["final_max_goal_distance_m"] <= 0.1
    assert safety["filter"]["deadlocks"] >= 1 and safety["filter"]["braked"] == 0
    assert all(f["commands"] > 0 and f["changed"] > 0 for f in safety["filter"]["agents"].values())

    result = run(SWAP, out=tmp_path / "off", safety="off", duration=20.0, plots=False)
    assert not result.succeeded and result.complete  # not converged
    metrics = result.metrics
    assert "filter" not in metrics["safety"]
    assert metrics["safety"]["contacts"]["steps"] > 0 and metrics["safety"]["min_footprint_gap_m"] < 0


@pytest.mark.slow
def test_flagship_with_safety_on_and_stamped_commands_runs_exactly_as_without(tmp_path):
    """The hexagon's robots never come near each other: the filters pass every command
    through unchanged, bit for bit, so the run ends where the pinned run does; and so it
    does with TwistStamped commands (``enable_stamped_cmd_vel``, as on a Jazzy
    TurtleBot3: the simulator then takes nothing else)."""
    scenario = tmp_path / "hexagon_stamped.yaml"
    hexagon = (ROOT / "choirbot_examples" / "scenarios" / "hexagon.yaml").read_text()
    scenario.write_text(hexagon + "enable_stamped_cmd_vel: true\n")
    result = run(scenario, out=tmp_path / "out", safety="on", plots=False)
    assert result.succeeded, result.end_reason
    metrics = result.metrics
    params = (tmp_path / "out" / "params.yaml").read_text()
    assert params.count("enable_stamped_cmd_vel: true") == 1 + 6 * 2  # simulator, controllers, filters
    assert metrics["safety"]["filter"]["changed"] == 0
    flagship_end(metrics)


@pytest.mark.slow
def test_double_integrators_filtered_in_their_own_processes(tmp_path):
    """The bearing formation's double integrators with safety on, every node its own
    process (filters included): the graph comes up, every filter filters every step,
    and the formation converges as it does unfiltered."""
    scenario = ROOT / "choirbot_examples" / "scenarios" / "bearing_formation.yaml"
    result = run(scenario, out=tmp_path, safety="on", layout="per-node", plots=False)
    assert result.succeeded, result.end_reason
    metrics = result.metrics
    assert metrics["processes"] == 2 + 4 * 2  # this one, the simulator, each agent's guidance and filter
    filters = metrics["safety"]["filter"]["agents"]
    assert sorted(filters) == [agent_namespace(i) for i in range(4)]
    steps = round(metrics["sim_time_s"] * 100)
    assert all(f["commands"] >= steps for f in filters.values())
    assert metrics["safety"]["contacts"]["steps"] == 0 and metrics["final_max_bearing_error_m"] <= 0.05


def integrator_world(context, sensing: float):
    from rclpy.parameter import Parameter

    from sim_bridge.simulator import Simulator

    params = {"robot": "single_integrator", "mode": "integrator", "sensing_range_m": sensing,
              "clock_rate_hz": 50.0, "physics_rate_hz": 50.0, "odom_rate_hz": 50.0}  # fmt: skip
    return Simulator(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def safety_node(context, ns: str):
    from rclpy.parameter import Parameter

    from choirbot.safety import SafetyFilter

    params = {"agent_id": agent_index(ns), "robot": "single_integrator", "safety_distance_m": 0.3}
    return SafetyFilter(context=context, namespace=ns, parameter_overrides=[Parameter(k, value=v)
                                                                            for k, v in params.items()])  # fmt: skip


@pytest.mark.slow
def test_timer_mode_filters_let_two_robots_swap_without_coming_closer_than_the_distance(context, executor):
    """Free-running simulator, filters on the latest data: two robots driven straight
    at each other's start stop short of each other, deadlocked, sidestep by the
    keep-right rule and pass; no two odometry samples closer than the safety distance
    (less 1 cm)."""
    from choirbot_interfaces.msg import SignedVector3
    from choirbot_interfaces.srv import SpawnRobot
    from nav_msgs.msg import Odometry
    from rclpy.node import Node

    from choirbot.core.leader_follower import waypoint_velocity

    sim = integrator_world(context, sensing=1.0)
    filters = [safety_node(context, agent_namespace(i)) for i in range(2)]
    driver = Node("driver", context=context)
    for node in (sim, *filters, driver):
        executor.add_node(node)
    spawn = driver.create_client(SpawnRobot, "/spawn_robot")
    goals = np.array([[1.0, 0.0], [-1.0, 0.0]])
    for i, ns in enumerate(("agent_0", "agent_1")):
        future = spawn.call_async(SpawnRobot.Request(robot_namespace=ns, x=-goals[i, 0], y=0.0, yaw=0.0))
        spin_until(executor, future.done, 10.0, f"{ns} to spawn")
    positions = np.full((2, 2), np.nan)
    closest = [np.inf]

    def on_odom(i: int, msg: Odometry) -> None:
        positions[i] = msg.pose.pose.position.x, msg.pose.pose.position.y
        closest[0] = min(closest[0], float(np.linalg.norm(positions[0] - positions[1])))

    namespaces = [agent_namespace(i) for i in range(2)]
    nominal = [driver.create_publisher(SignedVector3, f"/{ns}/velocity_des", TEAM_QOS) for ns in namespaces]
    for i, ns in enumerate(namespaces):
        driver.create_subscription(Odometry, f"/{ns}/odom", lambda m, i=i: on_odom(i, m), 10)

    def drive() -> None:
        for i, publisher in enumerate(nominal):
            if not np.isnan(positions[i, 0]):
                u = waypoint_velocity(positions[i], goals[i], 1.0, 0.5)
                publisher.publish(SignedVector3(x=float(u[0]), y=float(u[1])))

    driver.create_timer(0.02, drive)
    arrived = lambda: bool(np.all(np.linalg.norm(positions - goals, axis=1) < 0.05))  # noqa: E731
    spin_until(executor, arrived, 120.0, "the robots to swap")
    assert closest[0] >= 0.29
    assert all(f.counts["changed"] > 0 and f.rule.episodes >= 1 for f in filters)
    for node in (sim, *filters, driver):
        node.destroy_node()


def test_a_filter_that_senses_nothing_stops_its_robot(context, executor):
    """No simulator: no odometry, no sensed robots. A nominal command is not passed on
    blind: the filter commands zero and counts it as stale. A malformed sensed_robots
    message is dropped, not used."""
    from choirbot_interfaces.msg import SensedRobots, SignedVector3
    from geometry_msgs.msg import Vector3
    from rclpy.node import Node

    node = safety_node(context, "agent_0")
    driver = Node("driver", context=context)
    for n in (node, driver):
        executor.add_node(n)
    commands: list[Vector3] = []
    driver.create_subscription(Vector3, "/agent_0/velocity", commands.append, 10)
    publisher = driver.create_publisher(SignedVector3, "/agent_0/velocity_des", TEAM_QOS)
    matched = lambda: publisher.get_subscription_count() > 0 and node.output.publisher.get_subscription_count() > 0  # noqa: E731
    spin_until(executor, matched, 10.0, "discovery")
    publisher.publish(SignedVector3(x=0.5))
    spin_until(executor, lambda: bool(commands), 10.0, "the filter's command")
    assert (commands[0].x, commands[0].y) == (0.0, 0.0) and node.counts["stale"] == 1
    sensed = driver.create_publisher(SensedRobots, "/agent_0/sensed_robots", 10)
    spin_until(executor, lambda: sensed.get_subscription_count() > 0, 10.0, "discovery")
    sensed.publish(SensedRobots(names=["agent_1"]))  # a name without its pose: a broken tracker
    spin_until(executor, lambda: node.counts["rejected"] == 1, 10.0, "the broken message to be dropped")
    assert node.sensed is None
    for n in (node, driver):
        n.destroy_node()

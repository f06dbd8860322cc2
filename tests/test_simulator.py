"""The pybullet TurtleBot3 stand-in, driven over real ROS topics."""

import math
import re

import numpy as np
import pytest
from choirbot_interfaces.srv import SpawnRobot
from conftest import spin_until
from geometry_msgs.msg import Twist, Vector3
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Empty

from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.errors import ParameterError
from sim_bridge.simulator import Simulator


@pytest.fixture
def world(context, executor):
    sim = Simulator(
        context=context,
        parameter_overrides=[Parameter("paused", value=True), Parameter("real_time_factor", value=5.0)],
    )
    client = Node("sim_test_client", context=context)
    executor.add_node(sim)
    executor.add_node(client)
    yield sim, client
    sim.destroy_node()
    client.destroy_node()


def call(executor, client_node, srv_type, name, request):
    client = client_node.create_client(srv_type, name)
    spin_until(executor, client.service_is_ready, 10.0, f"service {name}")
    future = client.call_async(request)
    spin_until(executor, future.done, 10.0, f"answer from {name}")
    return future.result()


def drive(executor, sim, client, ns, x, y, yaw, v, w, duration, repeat=True):
    """Spawn a robot, command (v, w), run ``duration`` sim seconds; return the odometry at the end.

    The command is repeated at 50 Hz of wall time (as a controller would), or sent once.
    """
    result = call(
        executor, client, SpawnRobot, "/spawn_robot", SpawnRobot.Request(robot_namespace=ns, x=x, y=y, yaw=yaw)
    )
    assert result.success, result.message
    odoms = {}

    def on_odom(msg):
        odoms[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = msg

    client.create_subscription(Odometry, f"/{ns}/odom", on_odom, 10)
    pub = client.create_publisher(Twist, f"/{ns}/cmd_vel", 10)
    spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0, "simulator to subscribe cmd_vel")
    cmd = Twist()
    cmd.linear.x, cmd.angular.z = v, w
    pub.publish(cmd)
    if repeat:
        client.create_timer(0.02, lambda: pub.publish(cmd))
    spin_until(executor, lambda: sim.world.command(ns) != (0.0, 0.0), 5.0, "command to reach the simulator")
    start_ns = sim.sim_time_ns
    call(executor, client, Empty, "/unpause_physics", Empty.Request())
    end_ns = start_ns + round(duration * 1e9)
    spin_until(executor, lambda: end_ns in odoms, 30.0, f"odometry at t = {end_ns * 1e-9:g} s")
    call(executor, client, Empty, "/pause_physics", Empty.Request())
    return odoms[end_ns]


def test_straight_line_0p1_mps_for_2_s(world, executor):
    sim, client = world
    odom = drive(executor, sim, client, "bot", 1.0, -0.5, 0.3, 0.1, 0.0, 2.0)
    p = odom.pose.pose.position
    dx, dy = p.x - 1.0, p.y + 0.5
    assert math.hypot(dx, dy) == pytest.approx(0.2, abs=0.02)
    assert math.atan2(dy, dx) == pytest.approx(0.3, abs=0.05)  # along its heading
    assert odom.twist.twist.linear.x == pytest.approx(0.1, abs=0.01)  # body frame
    assert odom.header.frame_id == "odom"
    assert odom.child_frame_id == "base_footprint"


def test_turn_in_place(world, executor):
    sim, client = world
    odom = drive(executor, sim, client, "spinner", 0.0, 0.0, 0.0, 0.0, 1.0, 1.5)
    q = odom.pose.pose.orientation
    assert yaw_from_quaternion(q.x, q.y, q.z, q.w) == pytest.approx(1.5, abs=0.08)
    assert math.hypot(odom.pose.pose.position.x, odom.pose.pose.position.y) < 0.02
    assert odom.twist.twist.angular.z == pytest.approx(1.0, abs=0.05)


def test_commands_beyond_the_burger_are_clamped(world, executor):
    sim, client = world
    odom = drive(executor, sim, client, "racer", 0.0, 0.0, 0.0, 1.0, 0.0, 1.0)
    assert sim.world.command("racer") == (0.22, 0.0)
    assert odom.twist.twist.linear.x == pytest.approx(0.22, abs=0.01)
    assert sim.world.clamped_commands >= 1


def test_spawn_refuses_duplicates_and_overlaps(world, executor):
    _, client = world
    ok = call(executor, client, SpawnRobot, "/spawn_robot", SpawnRobot.Request(robot_namespace="a", x=0.0, y=0.0))
    assert ok.success
    dup = call(executor, client, SpawnRobot, "/spawn_robot", SpawnRobot.Request(robot_namespace="a", x=5.0, y=0.0))
    assert not dup.success and "already exists" in dup.message
    near = call(executor, client, SpawnRobot, "/spawn_robot", SpawnRobot.Request(robot_namespace="b", x=0.1, y=0.0))
    assert not near.success and "overlap 'a'" in near.message


def test_robots_spawned_with_the_world_from_parameters(context, executor):
    """``spawn_namespaces``/``spawn_poses``: the robots exist (their odometry, at their
    poses) once the node is built, and bad lists are named."""
    team = [
        Parameter("spawn_namespaces", value=["a", "b"]),
        Parameter("spawn_poses", value=[0.0, 0.0, 0.0, 2.0, 1.0, 1.5]),
    ]
    sim = Simulator(context=context, parameter_overrides=team)
    assert sorted(sim.world.names) == ["a", "b"]
    b = sim.world.state("b")
    assert (b.x, b.y, b.yaw) == pytest.approx((2.0, 1.0, 1.5), abs=1e-3)
    assert sim.count_publishers("/b/odom") == 1
    sim.destroy_node()
    cases = [
        ([0.0, 0.0, 0.0, 2.0], "'spawn_poses' must hold 3 numbers .* per robot .* \\(2 robots: 6 numbers\\), got 4"),
        ([0.0, 0.0, 0.0, 0.1, 0.0, 0.0], "cannot spawn 'b' at \\(0.100, 0.000\\): it would overlap 'a'"),
        ([0.0, 0.0, 0.0, 1.0, math.nan, 0.0], "cannot spawn 'b': pose of 'b' must be finite"),
    ]
    for poses, message in cases:
        bad = [Parameter("spawn_namespaces", value=["a", "b"]), Parameter("spawn_poses", value=poses)]
        with pytest.raises(ParameterError, match=message):
            Simulator(context=context, parameter_overrides=bad)


def test_watchdog_stops_a_robot_whose_commands_stop(world, executor):
    sim, client = world
    odom = drive(executor, sim, client, "orphan", 0.0, 0.0, 0.0, 0.1, 0.0, 2.0, repeat=False)
    # one command, then silence: 0.5 s of sim time at 0.1 m/s, then the watchdog stops it
    assert odom.pose.pose.position.x == pytest.approx(0.05, abs=0.01)
    assert odom.twist.twist.linear.x == pytest.approx(0.0, abs=1e-3)
    assert sim.watchdog_stops == 1


def test_kinematic_mode_integrates_the_unicycle_exactly(context, executor):
    sim = Simulator(
        context=context,
        parameter_overrides=[
            Parameter("paused", value=True),
            Parameter("real_time_factor", value=5.0),
            Parameter("mode", value="kinematic"),
        ],
    )
    client = Node("kinematic_client", context=context)
    for node in (sim, client):
        executor.add_node(node)
    odom = drive(executor, sim, client, "k", 1.0, 2.0, math.pi / 2, 0.1, 0.0, 2.0)
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == (pytest.approx(1.0, abs=1e-9), pytest.approx(2.2))
    assert odom.twist.twist.linear.x == pytest.approx(0.1)
    sim.destroy_node()
    client.destroy_node()


def test_kinematic_world_reports_overlapping_robots():
    from choirbot.core.robots import ROBOTS
    from sim_bridge.world import KinematicWorld

    world = KinematicWorld(1 / 200, ROBOTS["turtlebot3_burger"])
    world.add_robot("a", 0.0, 0.0, 0.0)
    world.add_robot("b", 0.5, 0.0, np.pi)
    assert world.touching() == []
    for name in ("a", "b"):
        world.set_command(name, 0.2, 0.0)  # towards each other
    world.step(300)  # 1.5 s: each has covered 0.3 m
    assert world.touching() == [("a", "b")]
    world.close()


@pytest.mark.parametrize(("mode", "steps"), [("dynamic", 500), ("integrator", 250)])
def test_every_world_reports_robots_in_contact(mode, steps):
    """Two robots driven into each other: the wheeled world's pybullet contacts (and
    the integrators' overlapping discs) name the pair."""
    from choirbot.core.references import resolved
    from choirbot.core.robots import ROBOTS

    model = ROBOTS["turtlebot3_burger" if mode == "dynamic" else "single_integrator"]
    world = resolved(model.worlds[mode])(1 / 200, model)
    world.add_robot("a", 0.0, 0.0, 0.0)
    world.add_robot("b", 0.6, 0.0, np.pi)
    world.step()
    assert world.touching() == []
    world.set_command("a", 0.2, 0.0)
    world.set_command("b", 0.2 if mode == "dynamic" else -0.2, 0.0)  # forwards, or in the world frame
    world.step(steps)  # wheels then push against each other; points overlap, not yet through
    assert world.touching() == [("a", "b")]
    world.close()


@pytest.mark.parametrize("mode", ["dynamic", "kinematic"])
def test_a_world_simulates_its_own_model_not_a_burger(mode):
    """A wider, slower differential-drive robot: its footprint and its limits are the
    world's (the world its model names for the mode), and a model without wheels is
    refused, named."""
    from dataclasses import replace

    from choirbot.core.references import resolved
    from choirbot.core.robots import ROBOTS
    from choirbot.core.unicycle import BURGER

    burger = ROBOTS["turtlebot3_burger"]
    slow = replace(burger, name="wide", footprint_radius=0.4, wheels=replace(BURGER, max_linear=0.1))
    make = resolved(slow.worlds[mode])
    world = make(1 / 200, slow)
    world.add_robot("a", 0.0, 0.0, 0.0)
    assert world.set_command("a", 0.2, 0.0) == (0.1, 0.0) and world.clamped_commands == 1
    world.close()
    if mode == "kinematic":  # footprints 0.4 m: touching at 0.79 m apart, where Burgers are not
        world = make(1 / 200, slow)
        world.add_robot("a", 0.0, 0.0, 0.0)
        world.add_robot("b", 0.79, 0.0, 0.0)
        assert world.touching() == [("a", "b")]
        world.close()
    with pytest.raises(ValueError, match="drives differential-drive robots; a single_integrator has no wheels"):
        make(1 / 200, ROBOTS["single_integrator"])


def test_unknown_mode_is_named(context):
    from choirbot.errors import ParameterError

    with pytest.raises(
        ParameterError,
        match=re.escape("parameter 'mode' must be one of ['dynamic', 'kinematic'] for a turtlebot3_burger, got 'fast'"),
    ):
        Simulator(context=context, parameter_overrides=[Parameter("mode", value="fast")])


def test_integrators_are_integrated_exactly_within_their_limits():
    from choirbot.core.robots import ROBOTS
    from sim_bridge.world import IntegratorWorld

    single = IntegratorWorld(0.01, ROBOTS["single_integrator"])
    single.add_robot("a", 1.0, 2.0, 0.7)
    assert single.set_command("a", 0.3, -0.4) == (0.3, -0.4)
    single.step(100)
    s = single.state("a")
    assert (s.x, s.y, s.yaw, s.v, s.vy) == pytest.approx((1.3, 1.6, 0.0, 0.3, -0.4))
    assert single.set_command("a", 3.0, 4.0) == pytest.approx((0.6, 0.8))  # 5 m/s: clamped to 1 m/s
    assert single.clamped_commands == 1
    double = IntegratorWorld(0.01, ROBOTS["double_integrator"])
    double.add_robot("b", 0.0, 0.0, 0.0)
    double.set_command("b", 0.5, 0.0)
    double.step(100)  # 1 s at 0.5 m/s^2: x = a t^2 / 2
    assert (double.state("b").x, double.state("b").v) == pytest.approx((0.25, 0.5))
    double.step(200)  # at the speed limit, 1 m/s, from t = 2 s (x = 1 m) to t = 3 s
    assert (double.state("b").x, double.state("b").v) == pytest.approx((2.0, 1.0))
    assert double.stop("b") and not double.stop("b")  # the watchdog brakes it, once
    double.step(150)  # at 1 m/s^2 it stands still after 1 s, 0.5 m further
    assert (double.state("b").x, double.state("b").v) == pytest.approx((2.5, 0.0))


@pytest.mark.parametrize(("robot", "topic"), [("single_integrator", "velocity"), ("double_integrator", "acceleration")])
def test_integrator_robots_take_their_command_topic_and_report_a_world_frame_twist(context, executor, robot, topic):
    from geometry_msgs.msg import Vector3

    sim = Simulator(context=context, parameter_overrides=[Parameter("robot", value=robot)])
    client = Node("integrator_client", context=context)
    executor.add_node(sim)
    executor.add_node(client)
    assert call(executor, client, SpawnRobot, "/spawn_robot", SpawnRobot.Request(robot_namespace="p", x=1.0)).success
    odoms: list[Odometry] = []
    client.create_subscription(Odometry, "/p/odom", odoms.append, 100)
    pub = client.create_publisher(Vector3, f"/p/{topic}", 10)
    spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0, f"/p/{topic} matched")
    pub.publish(Vector3(x=float("nan"), y=0.0))  # refused
    client.create_timer(0.02, lambda: pub.publish(Vector3(x=0.0, y=0.4)))  # along +y
    spin_until(executor, lambda: odoms and odoms[-1].twist.twist.linear.y > 0.1, 10.0, "moving along +y")
    msg = odoms[-1]
    assert msg.pose.pose.orientation.w == 1.0 and msg.twist.twist.linear.x == 0.0
    assert msg.pose.pose.position.x == 1.0 and msg.pose.pose.position.y > 0.0
    assert sim.rejected_commands == 1
    sim.destroy_node()
    client.destroy_node()


def test_a_real_turtlebot3_profile_and_motion_capture(context, executor):
    """As a namespaced Jazzy TurtleBot3 in a lab: TwistStamped commands truncated to
    0.01 m/s and clamped by the firmware, no cmd_vel timeout, prefixed frames on /tf,
    odometry from zero where it stood; motion capture in the world frame, late, noisy
    and with samples lost."""
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rclpy.qos import qos_profile_sensor_data
    from tf2_msgs.msg import TFMessage

    from choirbot.core.robots import REAL_TURTLEBOT3

    mocap = {"mocap_rate_hz": 100.0, "mocap_latency_sec": 0.02, "mocap_noise_m": 0.001, "mocap_dropout": 0.1}
    sim = Simulator(
        context=context,
        parameter_overrides=[
            Parameter("paused", value=True),
            Parameter("real_time_factor", value=5.0),
            *[Parameter(k, value=v) for k, v in {**REAL_TURTLEBOT3, **mocap}.items()],
            Parameter("publish_ground_truth", value=True),
        ],
    )
    client = Node("sim_test_client", context=context)
    for node in (sim, client):
        executor.add_node(node)
    assert call(executor, client, SpawnRobot, "/spawn_robot",
                SpawnRobot.Request(robot_namespace="bot", x=1.0, y=2.0, yaw=math.pi / 2)).success  # fmt: skip
    odoms, tfs, poses, truths = [], [], [], []
    client.create_subscription(Odometry, "/bot/odom", odoms.append, 10)
    client.create_subscription(Odometry, "/bot/ground_truth", truths.append, 10)
    client.create_subscription(TFMessage, "/tf", tfs.append, 10)
    client.create_subscription(PoseStamped, "/vrpn_mocap/bot/pose", poses.append, qos_profile_sensor_data)
    pub = client.create_publisher(TwistStamped, "/bot/cmd_vel", 10)
    spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0, "simulator to subscribe cmd_vel")
    command = TwistStamped()
    command.twist.linear.x, command.twist.angular.z = 0.3, 0.0149
    pub.publish(command)
    spin_until(executor, lambda: sim.world.command("bot") != (0.0, 0.0), 5.0, "the command")
    assert sim.world.command("bot") == (0.21, 0.01)  # firmware limit; 1.49 truncated to 1
    command.twist.linear.x, command.twist.angular.z = 0.1234, 0.0
    pub.publish(command)  # once: a real TurtleBot3 runs it until told otherwise
    spin_until(executor, lambda: sim.world.command("bot") == (0.12, 0.0), 5.0, "the second command")
    call(executor, client, Empty, "/unpause_physics", Empty.Request())
    spin_until(executor, lambda: sim.sim_time_ns >= 2e9, 30.0, "2 s of sim time")
    call(executor, client, Empty, "/pause_physics", Empty.Request())
    spin_until(executor, lambda: odoms and odoms[-1].header.stamp.sec >= 2, 10.0, "the last odometry")
    odom = odoms[-1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("bot/odom", "bot/base_footprint")
    p = odom.pose.pose.position
    assert p.x == pytest.approx(0.24, abs=0.02) and abs(p.y) < 0.01  # straight ahead, in its own frame
    assert sim.watchdog_stops == 0
    assert 2 * 20 - 2 <= len(odoms) <= 2 * 20 + 3  # about 20 Hz
    t = tfs[-1].transforms[0]
    assert (t.header.frame_id, t.child_frame_id) == ("bot/odom", "bot/base_footprint")
    assert (t.transform.translation.x, t.header.stamp) == (p.x, odom.header.stamp)
    truth = sim.world.state("bot")
    assert truths[-1].header.frame_id == "world" and truths[-1].header.stamp == odom.header.stamp
    # the same pose: odometry from (1, 2) facing +y, ground truth in the world frame
    g = truths[-1].pose.pose.position
    assert (g.x, g.y) == pytest.approx((1.0 - p.y, 2.0 + p.x), abs=1e-12)
    last = poses[-1]
    assert last.header.frame_id == "world"
    assert (last.pose.position.x, last.pose.position.y) == pytest.approx((truth.x, truth.y - 0.12 * 0.02), abs=0.005)
    end = sim.sim_time_ns * 1e-9
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in poses])
    assert stamps[-1] <= end - 0.02 + 1e-9  # published 20 ms after capture
    captured = round(end * 100) - 2
    assert 0.8 * captured <= len(poses) <= 0.97 * captured and sim.mocap.dropped > 0
    for node in (sim, client):
        executor.remove_node(node)
        node.destroy_node()


def test_the_team_state_reaches_the_monitor_in_its_order(context, executor):
    """/team/state: the simulator's whole team in one message at team_state_rate_hz,
    which the runner's monitor records in its own robot order (here not the spawn
    order), an integrator's speed as |v|, stamped by sim time."""
    from choirbot.runner.monitor import TeamMonitor

    team = [("robot", "single_integrator"), ("spawn_namespaces", ["b", "a"]),
            ("spawn_poses", [3.0, 0.0, 0.0, -1.0, 2.0, 0.0]), ("team_state_rate_hz", 20.0),
            ("real_time_factor", 5.0), ("paused", True), ("cmd_vel_timeout_sec", 0.0)]  # fmt: skip
    sim = Simulator(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in team])
    monitor = TeamMonitor(["a", "b"], holonomic=True, context=context)
    driver = Node("team_state_driver", context=context)
    for node in (sim, monitor, driver):
        executor.add_node(node)
    pub = driver.create_publisher(Vector3, "/a/velocity", 10)
    spin_until(executor, lambda: pub.get_subscription_count() > 0 and monitor.count_publishers("/team/state"), 10.0,
               "matching")  # fmt: skip
    pub.publish(Vector3(x=0.3, y=-0.4))
    spin_until(executor, lambda: sim.world.command("a") == (0.3, -0.4), 10.0, "the command")
    call(executor, driver, Empty, "/unpause_physics", Empty.Request())
    spin_until(executor, lambda: len(monitor.recording.times) >= 6, 20.0, "six samples")
    times, states = monitor.recording.arrays()
    assert np.diff(times) == pytest.approx(0.05)  # one message, hence one sample, per 0.05 s of sim time
    np.testing.assert_allclose(states[:, 1, :2], [[3.0, 0.0]] * len(times))  # b stands
    np.testing.assert_allclose(states[:, 0, 3], 0.5)  # a moves at |(0.3, -0.4)|
    np.testing.assert_allclose(states[:, 0, :2], np.column_stack([-1 + 0.3 * times, 2 - 0.4 * times]), atol=1e-9)
    assert monitor.latest_stamp_ns == [round(times[-1] * 1e9)] * 2
    for node in (sim, monitor, driver):
        node.destroy_node()


@pytest.mark.parametrize("n", [40, 400], ids=["every pair", "a k-d tree's candidates"])
def test_close_pairs_and_the_smallest_distance_are_every_pair_s(n):
    """Against every pair's distance, on a crowd with pairs at the distance exactly
    (not close: strictly nearer) and points in 3-D (the plane's distance for the pairs,
    all three for the smallest distance), small enough for every pair and not."""
    from choirbot.core.proximity import EVERY_PAIR_UP_TO, close_pairs, min_pairwise_distance
    from sim_bridge.contacts import close_names

    rng = np.random.default_rng(3)
    points = np.vstack([rng.uniform(0, 0.4 * np.sqrt(n), (n, 3)),
                        [[50.0, 50.0, 0.0], [50.25, 50.0, 5.0], [50.0, 50.25, 0.0]]])  # fmt: skip
    assert (len(points) > EVERY_PAIR_UP_TO) == (n == 400)
    names = [f"r{k}" for k in range(len(points))]
    d = 0.25
    every = [(a, b) for a in range(len(points)) for b in range(a + 1, len(points))
             if (points[a, 0] - points[b, 0]) ** 2 + (points[a, 1] - points[b, 1]) ** 2 < d * d]  # fmt: skip
    assert close_pairs(points, d).tolist() == [list(pair) for pair in every] and len(every) > 3
    assert close_names(names, points, d) == [(names[a], names[b]) for a, b in every]
    assert (n, n + 1) not in every and close_pairs(points[:1], d).shape == (0, 2)
    closest = min(np.linalg.norm(points[a] - points[b]) for a in range(len(points)) for b in range(a))
    assert min_pairwise_distance(points) == closest


def test_the_contact_log_keeps_each_pairs_runs_of_consecutive_ticks():
    """A pair's contacts as runs of ticks, new pairs named once, and the figures cut at
    the run's end: what the simulator touched after it is not the run's."""
    from sim_bridge.contacts import ContactLog

    log = ContactLog()
    assert log.add([("a", "b")], 1) == ["a-b"]
    assert log.add([("a", "b"), ("b", "c")], 2) == ["b-c"]
    assert log.add([], 3) == []
    assert log.add([("a", "b")], 4) == []  # touched before: not new
    assert log.runs == {"a-b": [[1, 2], [4, 4]], "b-c": [[2, 2]]}
    figures = log.figures(10**7, 2 * 10**7)  # the run ended at tick 2
    assert (figures["steps"], figures["pair_steps"], figures["pairs"]) == (2, 3, 2)
    assert figures["tick_ns"] == 10**7 and figures["runs"] is log.runs

"""Lockstep simulation: the clock waits for every robot, and runs repeat exactly.

In-process tests drive the real simulator and controller over DDS; the last one runs
the real runner twice, once beside processes that keep both cores busy.
"""

import math
import time

import numpy as np
import pytest
from choirbot_interfaces.msg import SignedVector3
from choirbot_interfaces.srv import SpawnRobot
from conftest import cpu_hogs, spin_until
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_srvs.srv import Empty
from test_run_formation import flagship_end

from choirbot.controller import UnicycleVelocityController
from choirbot.core.formation import rigidity
from choirbot.core.scenario import team_scenario
from choirbot.ros.cdr import read_odometry
from choirbot.ros.qos import TEAM_QOS
from choirbot.runner import run
from choirbot.runner.laws import resolve_law
from choirbot.runner.plan import FLAGSHIP
from sim_bridge.simulator import Simulator


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


@pytest.fixture
def lockstep_world(request, context, executor):
    """A paused lockstep simulator with robots a and b, and a test node on their topics
    (indirect parameters: more simulator parameters)."""
    extra = getattr(request, "param", {})
    sim = Simulator(
        context=context,
        parameter_overrides=[
            Parameter("paused", value=True),
            Parameter("lockstep", value=True),
            Parameter("real_time_factor", value=0.0),
            Parameter("lockstep_timeout_sec", value=1.0),
            *(Parameter(name, value=value) for name, value in extra.items()),
        ],
    )
    node = Node("lockstep_test", context=context)
    executor.add_node(sim)
    executor.add_node(node)
    client = node.create_client(SpawnRobot, "/spawn_robot")
    spin_until(executor, client.service_is_ready, 10.0, "/spawn_robot")
    for name, x in (("a", 0.0), ("b", 2.0)):
        future = client.call_async(SpawnRobot.Request(robot_namespace=name, x=x, y=0.0, yaw=0.0))
        spin_until(executor, future.done, 10.0, f"spawning {name}")
        assert future.result().success
    odoms: dict[str, list[Odometry]] = {"a": [], "b": []}
    pubs = {}
    for name in odoms:
        node.create_subscription(Odometry, f"/{name}/odom", odoms[name].append, 100)
        pubs[name] = node.create_publisher(Twist, f"/{name}/cmd_vel", TEAM_QOS)
        spin_until(executor, lambda p=pubs[name]: p.get_subscription_count() > 0, 10.0, "cmd_vel matched")
    spin_until(executor, lambda: sim.count_subscribers("/a/odom") > 0 and sim.count_subscribers("/b/odom") > 0,
               10.0, "odom matched")  # fmt: skip
    unpause = node.create_client(Empty, "/unpause_physics")
    future = unpause.call_async(Empty.Request())
    spin_until(executor, future.done, 10.0, "unpause")
    yield sim, odoms, pubs, node
    sim.destroy_node()
    node.destroy_node()


def command(pub, v: float) -> None:
    msg = Twist()
    msg.linear.x = v
    pub.publish(msg)


def test_the_clock_waits_for_every_robot_a_slow_one_too_and_counts_a_gone_one_late(lockstep_world, executor):
    """A robot whose commands' sender is alive is slow, and waited for; one whose sender
    has gone (here its publisher destroyed; a sender in another process that dies loses
    its DDS liveliness within its lease, as the killed agents of tests/test_run_formation.py
    do) is counted late after ``lockstep_timeout_sec`` (1 s here)."""
    sim, odoms, pubs, node = lockstep_world
    spin_until(executor, lambda: odoms["a"] and odoms["b"], 10.0, "step 0's odometry")
    assert stamp_ns(odoms["a"][0]) == 0
    for step in range(1, 4):  # both robots answer: one step each time, never more
        command(pubs["a"], 0.1)
        command(pubs["b"], 0.1)
        spin_until(executor, lambda s=step: stamp_ns(odoms["a"][-1]) == s * 10**7, 5.0, f"step {step}")
        assert sim.sim_time_ns == step * 10**7
    command(pubs["a"], 0.1)  # b is slow: silent for twice the timeout, its sender alive
    started = time.monotonic()
    spin_until(executor, lambda: time.monotonic() - started > 2.0, 5.0, "twice the timeout")
    assert sim.sim_time_ns == 3 * 10**7 and not sim.gate.late_steps  # still waiting for b
    command(pubs["b"], 0.1)
    spin_until(executor, lambda: sim.sim_time_ns == 4 * 10**7, 5.0, "step 4, once b is in")
    command(pubs["a"], 0.1)
    node.destroy_publisher(pubs["b"])  # b's sender is gone: no step, until b is counted late
    started = time.monotonic()
    spin_until(executor, lambda: sim.sim_time_ns == 5 * 10**7, 5.0, "the step after b's timeout")
    assert time.monotonic() - started > 0.9
    assert sim.gate.late_steps == {"b": 1}
    command(pubs["a"], 0.1)  # b is no longer waited for: a alone drives the clock now ...
    spin_until(executor, lambda: sim.sim_time_ns == 6 * 10**7, 2.0, "a step without b")
    back = node.create_publisher(Twist, "/b/cmd_vel", TEAM_QOS)
    spin_until(executor, lambda: back.get_subscription_count() > 0, 10.0, "b's new sender matched")
    command(back, 0.1)  # ... until b's commands come back
    spin_until(executor, lambda: "b" not in sim.gate.late, 2.0, "b waited for again")


def test_a_robot_not_yet_heard_from_is_not_late_after_one_timeout(lockstep_world, executor):
    """Its first command comes with the end of its nodes' start-up, which on a loaded
    machine outlasts a step's wait: it gets sim_bridge.lockstep.ALIVE_COMMAND_WAIT_SEC (12 s) instead."""
    sim, odoms, pubs, _ = lockstep_world
    spin_until(executor, lambda: odoms["a"] and odoms["b"], 10.0, "step 0's odometry")
    command(pubs["a"], 0.1)  # b says nothing yet
    started = time.monotonic()
    spin_until(executor, lambda: time.monotonic() - started > 2.0, 5.0, "two lockstep timeouts")
    assert sim.sim_time_ns == 0 and not sim.gate.late_steps  # still waiting for b
    command(pubs["b"], 0.1)
    spin_until(executor, lambda: sim.sim_time_ns == 10**7, 5.0, "step 1, once b is in")
    assert not sim.gate.late_steps


@pytest.mark.parametrize("lockstep_world", [{"pause_at_sec": 0.02}], indirect=True)
def test_the_simulator_pauses_at_the_step_asked_for(lockstep_world, executor):
    """Fault injection relies on it: the step at ``pause_at_sec`` is published, then
    sim time stands still, whatever the robots send, until it is unpaused."""
    sim, odoms, pubs, _ = lockstep_world
    for step in range(1, 3):
        spin_until(executor, lambda s=step: len(odoms["a"]) == s and len(odoms["b"]) == s, 5.0, f"step {step - 1}")
        command(pubs["a"], 0.1)
        command(pubs["b"], 0.1)
    spin_until(executor, lambda: odoms["a"] and stamp_ns(odoms["a"][-1]) == 2 * 10**7, 5.0, "step 2")
    assert sim.paused and sim.sim_time_ns == 2 * 10**7
    command(pubs["a"], 0.1)
    command(pubs["b"], 0.1)
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    assert sim.sim_time_ns == 2 * 10**7
    sim._set_paused(False, Empty.Response())
    spin_until(executor, lambda: sim.sim_time_ns == 3 * 10**7, 5.0, "the step after the pause")


def test_a_step_is_sent_again_to_a_robot_that_did_not_answer_it(lockstep_world, executor):
    _, odoms, pubs, _ = lockstep_world
    spin_until(executor, lambda: odoms["a"] and odoms["b"], 10.0, "step 0's odometry")
    command(pubs["a"], 0.0)  # b does not answer: its step-0 odometry comes again, same stamp
    spin_until(executor, lambda: len(odoms["b"]) >= 2, 2.0, "the resent odometry")
    assert stamp_ns(odoms["b"][1]) == stamp_ns(odoms["b"][0]) == 0
    assert len(odoms["a"]) == 1  # a answered: nothing resent to it


def test_lockstep_controller_pairs_each_velocity_with_its_steps_odometry(context, executor):
    """A velocity that overtakes its step's odometry waits for it, and uses its heading."""
    controller = UnicycleVelocityController(
        "pubsub", "odom", context=context,
        parameter_overrides=[Parameter("agent_id", value=0), Parameter("lockstep", value=True)],
    )  # fmt: skip
    node = Node("pairing_test", context=context)
    executor.add_node(controller)
    executor.add_node(node)
    commands: list[Twist] = []
    node.create_subscription(Twist, "cmd_vel", commands.append, 10)
    odom_pub = node.create_publisher(Odometry, "odom", 10)
    vel_pub = node.create_publisher(SignedVector3, "velocity", TEAM_QOS)
    for pub in (odom_pub, vel_pub):
        spin_until(executor, lambda p=pub: p.get_subscription_count() > 0, 10.0, "controller subscribed")

    def odom(step: int, yaw: float) -> None:
        msg = Odometry()
        msg.header.stamp.nanosec = step * 10**7
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        odom_pub.publish(msg)

    odom(0, 0.0)
    spin_until(executor, lambda: controller.current_pose.stamp_ns == 0, 5.0, "odometry of step 0")
    vel_pub.publish(SignedVector3(x=0.1))
    spin_until(executor, lambda: len(commands) == 1, 5.0, "step 0's command")
    assert commands[0].linear.x > 0 and abs(commands[0].angular.z) < 1e-9  # heading along u
    vel_pub.publish(SignedVector3(x=0.1))  # step 1's velocity, before step 1's odometry
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    assert len(commands) == 1, "a command was computed from the previous step's heading"
    odom(1, math.pi / 2)  # now facing +y: u along +x is 90 degrees to the right
    spin_until(executor, lambda: len(commands) == 2, 5.0, "step 1's command")
    assert commands[1].angular.z < 0
    controller.destroy_node()
    node.destroy_node()


def test_odometry_is_read_from_its_serialized_form_exactly():
    rng = np.random.default_rng(0)
    for frame, child in (("odom", "base_footprint"), ("", ""), ("a", "bc"), ("abcdefg", "x" * 13)):
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = frame, child
        msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
        values = rng.normal(size=13)
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = values[:7]
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = values[7:]
        msg.pose.covariance = rng.normal(size=36).tolist()
        msg.twist.covariance = rng.normal(size=36).tolist()
        stamp, got = read_odometry(serialize_message(msg))
        assert stamp == 12 * 10**9 + 345
        np.testing.assert_array_equal(got, values)


TEAMS = [(24, "grid4x6", "dynamic", 100.0), (100, "grid10x10", "kinematic", 10.0), (7, "polygon7", "dynamic", 100.0)]


@pytest.mark.parametrize("n, name, mode, rate", TEAMS)
def test_team_of_n_robots_is_one_option_away(n, name, mode, rate):
    scenario = team_scenario(n)
    assert (scenario.n, scenario.name, scenario.simulator_mode, scenario.rate_hz) == (n, name, mode, rate)
    resolve_law(scenario)
    assert rigidity(scenario.target, scenario.parameter("weights"))["rigid"]
    assert scenario.adjacency.sum(axis=1).max() <= 6


@pytest.mark.slow
def test_the_flagship_beside_cpu_hogs_ends_where_it_ends_idle(tmp_path):
    """Where it ends idle, on any machine: :data:`test_run_formation.FLAGSHIP_END`."""
    with cpu_hogs():
        result = run(FLAGSHIP, out=tmp_path / "loaded", plots=False)
    assert result.succeeded, result.end_reason
    assert result.metrics["performance"]["late_steps"] == {}, result.metrics["performance"]
    flagship_end(result.metrics)  # to the last bit


def test_a_recording_samples_by_stamp_whatever_the_arrival_order():
    from choirbot.core.recording import Recording

    steps = [(k * 10**7, i, (float(k), float(i), 0.0, 0.0, 0.0, 0.0, 0.0)) for k in range(20) for i in range(3)]
    in_order, shuffled = Recording(3, 5 * 10**7), Recording(3, 5 * 10**7)
    for stamp, i, state in steps:
        in_order.add(i, stamp, state)
    rng = np.random.default_rng(1)
    for stamp, i, state in steps[1:]:  # robot 0's first odometry is lost, and robots interleave
        if rng.random() < 0.5 and stamp > 0:
            shuffled.add((i + 1) % 3, stamp, (float(stamp // 10**7), float((i + 1) % 3), 0.0, 0.0, 0.0, 0.0, 0.0))
        shuffled.add(i, stamp, state)
    assert in_order.times == pytest.approx([0.0, 0.05, 0.1, 0.15])
    assert shuffled.times[1:] == in_order.times[1:]  # the first period's sample is its first complete stamp
    np.testing.assert_array_equal(np.array(shuffled.states[1:]), np.array(in_order.states[1:]))

"""Guidance and controller nodes: their parameters and what they publish."""

import math

import pytest
from choirbot_interfaces.msg import SignedVector3
from conftest import spin_until
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from choirbot.controller import Controller, FullStateController, UnicycleVelocityController
from choirbot.core.parameters import law_parameters
from choirbot.core.scenario import load_scenario
from choirbot.errors import ParameterError, ScenarioError
from choirbot.guidance import FormationControlGuidance, OptimizationGuidance
from choirbot.ros.qos import TEAM_QOS
from choirbot.runner.laws import resolve_law

GOOD = {"agent_id": 0, "N": 3, "in_neigh": [1, 2], "out_neigh": [1, 2], "weights": [0.0, 3.0, 3.0]}


def make_guidance(context, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return FormationControlGuidance(
        100.0, 0.1, "pubsub", "odom", namespace="agent_0", context=context, parameter_overrides=overrides
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"agent_id": None}, "parameter 'agent_id' (id of this agent) is missing; it must be an integer"),
        ({"N": "six"}, "parameter 'N' (number of agents) must be an integer, got 'six' (string)"),
        ({"agent_id": 3}, "parameter 'agent_id' must be in 0..2, got 3"),
        ({"in_neigh": [1, 5]}, "parameter 'in_neigh' holds 5, which is not another agent's id"),
        ({"out_neigh": [0]}, "parameter 'out_neigh' holds 0"),
        ({"weights": [0, 3, 3]}, "parameter 'weights' (desired distance to each agent (m)) must be a list of floats"),
        ({"weights": [0.0, 3.0]}, "parameter 'weights' must hold N = 3 distances, got 2"),
        ({"weights": [0.0, 3.0, 0.0]}, "parameter 'weights' entry 2 (desired distance to neighbour 2)"),
        ({"gain": -1.0}, "parameter 'gain' must be positive, got -1.0"),
    ],
)
def test_bad_parameters_are_named(context, change, message):
    params = {k: v for k, v in {**GOOD, **change}.items() if v is not None}
    with pytest.raises(ParameterError) as err:
        make_guidance(context, **params)
    assert "/agent_0/guidance" in str(err.value)
    assert message in str(err.value)


def test_entry_point_reports_a_missing_parameter_without_traceback(tmp_path):
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "choirbot_examples.formationcontrol.guidance", "--ros-args", "-p", "N:=6"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert "error: /guidance: parameter 'agent_id' (id of this agent) is missing" in out.stderr
    assert "Traceback" not in out.stderr


def test_controller_maps_world_velocity_to_unicycle_commands(context, executor):
    controller = UnicycleVelocityController(
        "pubsub", "odom", namespace="agent_0", context=context, parameter_overrides=[Parameter("agent_id", value=0)]
    )
    peer = Node("peer", context=context)
    for node in (controller, peer):
        executor.add_node(node)
    odom_pub = peer.create_publisher(Odometry, "/agent_0/odom", 10)
    vel_pub = peer.create_publisher(SignedVector3, "/agent_0/velocity", TEAM_QOS)
    got = []
    peer.create_subscription(Twist, "/agent_0/cmd_vel", got.append, 10)
    spin_until(executor, lambda: odom_pub.get_subscription_count() and vel_pub.get_subscription_count(), 10.0, "match")
    odom = Odometry()
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(math.pi / 4), math.cos(math.pi / 4)
    odom_pub.publish(odom)  # facing +y
    spin_until(executor, lambda: controller.current_pose.orientation is not None, 5.0, "odometry")
    vel_pub.publish(SignedVector3(x=0.0, y=0.2, z=0.0))  # straight ahead
    vel_pub.publish(SignedVector3(x=1.0, y=0.0, z=0.0))  # to the robot's right, fast
    spin_until(executor, lambda: len(got) >= 2, 5.0, "two cmd_vel messages")
    assert got[0].linear.x == pytest.approx(0.5 * 0.2)
    assert got[0].angular.z == pytest.approx(0.0, abs=1e-9)
    assert got[1].linear.x == pytest.approx(0.0, abs=1e-9)
    assert got[1].angular.z == pytest.approx(-math.pi / 8)
    controller.destroy_node()
    peer.destroy_node()


def test_a_stamped_controller_sends_twiststamped_with_its_odometry_stamp(context, executor):
    """``enable_stamped_cmd_vel`` (a Jazzy TurtleBot3's): cmd_vel is TwistStamped, stamped
    with the odometry the command was computed from."""
    from geometry_msgs.msg import TwistStamped

    params = [Parameter("agent_id", value=0), Parameter("enable_stamped_cmd_vel", value=True)]
    controller = UnicycleVelocityController(
        "pubsub", "odom", namespace="agent_0", context=context, parameter_overrides=params
    )
    peer = Node("peer", context=context)
    for node in (controller, peer):
        executor.add_node(node)
    odom_pub = peer.create_publisher(Odometry, "/agent_0/odom", 10)
    vel_pub = peer.create_publisher(SignedVector3, "/agent_0/velocity", TEAM_QOS)
    got: list[TwistStamped] = []
    peer.create_subscription(TwistStamped, "/agent_0/cmd_vel", got.append, 10)
    spin_until(executor, lambda: odom_pub.get_subscription_count() and vel_pub.get_subscription_count(), 10.0, "match")
    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = 3, 250_000_000
    odom.pose.pose.orientation.w = 1.0  # facing +x
    odom_pub.publish(odom)
    spin_until(executor, lambda: controller.current_pose.orientation is not None, 5.0, "odometry")
    vel_pub.publish(SignedVector3(x=0.2))
    spin_until(executor, lambda: bool(got), 5.0, "a cmd_vel message")
    assert got[0].twist.linear.x == pytest.approx(0.5 * 0.2)
    assert (got[0].header.stamp.sec, got[0].header.stamp.nanosec) == (3, 250_000_000)
    controller.destroy_node()
    peer.destroy_node()


class _Solver(OptimizationGuidance):
    """The least optimisation law: what its base declares, nothing more."""

    def message_shape(self) -> tuple[int, ...]:
        return (2,)


IDS = {"agent_id": 0, "N": 3, "in_neigh": [1, 2], "out_neigh": [1, 2]}


@pytest.mark.parametrize(
    ("cls", "args", "params"),
    [
        (FormationControlGuidance, (100.0, 0.1), GOOD),
        (_Solver, (20.0,), {**IDS, "lockstep": True, "max_speed": 1.0}),
        (Controller, (), {"agent_id": 0}),
        (UnicycleVelocityController, (), {"agent_id": 0}),
        (FullStateController, (), {"agent_id": 0}),
    ],
    ids=["formation", "optimisation", "controller", "unicycle", "full_state"],
)
def test_a_node_declares_the_ros_parameters_its_classes_list(context, cls, args, params):
    """What the runner refuses a law's parameters (choirbot.runner.laws.reserved) is
    what a real node declares, its law's parameters and rclpy's per-topic QoS aside."""
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    node = cls(*args, "pubsub", "odom", namespace="agent_0", context=context, parameter_overrides=overrides)
    try:
        declared = {name for name in node.list_parameters([], 0).names if not name.startswith("qos_overrides.")}
    finally:
        node.destroy_node()
    assert declared - set(law_parameters(cls)) == cls.declared_parameters()


NAMED_AS_ITS_NODE = """
from choirbot.controller import UnicycleVelocityController
from choirbot.guidance import DistributedControlGuidance, LawParameter


class Still(DistributedControlGuidance):
    {guidance} = LawParameter(0.0, "a law's parameter")

    def evaluate_velocity(self, neigh_data):
        return [0.0, 0.0, 0.0]


class Slow(UnicycleVelocityController):
    {controller} = LawParameter(0.0, "a law's parameter")
"""


@pytest.mark.parametrize(
    ("guidance", "controller", "refused"),
    [
        ("pose_source", "speed", "guidance.class '{law}:Still' declares parameter(s) ['pose_source']"),
        ("speed", "pose_timeout_sec", "controller.class '{law}:Slow' declares parameter(s) ['pose_timeout_sec']"),
        ("mocap_topic", "speed", "guidance.class '{law}:Still' declares parameter(s) ['mocap_topic']"),
    ],
)
def test_a_law_parameter_named_as_its_node_s_own_is_refused(tmp_path, guidance, controller, refused):
    law = tmp_path / "law.py"
    law.write_text(NAMED_AS_ITS_NODE.format(guidance=guidance, controller=controller))
    path = tmp_path / "s.yaml"
    path.write_text("N: 2\ngraph: ring\ninitial: {positions: [[0, 0], [1, 0]]}\n"
                    "guidance: {class: 'law.py:Still'}\ncontroller: {class: 'law.py:Slow'}\n")  # fmt: skip
    with pytest.raises(ScenarioError) as err:
        resolve_law(load_scenario(path))
    assert refused.format(law=law) in str(err.value)
    assert "the toolbox's nodes use those names (for ROS parameters of their own, or attributes)" in str(err.value)

"""The nodes as they run on real robots: on timers and wall time, never blocking, safe
when their data stop. Real nodes on real DDS, in this process."""

import math
import time

import numpy as np
import pytest
from choirbot_interfaces.msg import NeighborData, SignedTwist, SignedVector3
from conftest import Spinner, spin_until
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from choirbot.communicator import NEIGHBOR_WIRE, QOS
from choirbot.errors import ParameterError
from choirbot.ros.pose import Pose, subscribe_pose
from choirbot.ros.qos import TEAM_QOS
from choirbot.safety import CommandWatchdog
from choirbot_examples.formationcontrol import make_controller, make_guidance

RATE_HZ = 20.0
#: The exchange's timeout: longer than anything a loaded machine does between two
#: callbacks, so that a wait this long inside a callback would show.
WAIT_SEC = 2.0


class Robot:
    """A stand-in for agent 0's robot and agent 1, on an executor and thread of their
    own: odometry at 50 Hz, a velocity for agent 0's controller at 10 Hz (the time of
    each is kept, to time the controller's answer), and agent 1's data, mirrored from
    agent 0's rounds, until ``silent``."""

    def __init__(self, context) -> None:
        self.node = Node("robot_stand_in", context=context)
        self.odom = self.node.create_publisher(Odometry, "/agent_0/odom", 10)
        self.velocity = self.node.create_publisher(SignedVector3, "/agent_0/velocity", TEAM_QOS)
        self.neighbor = self.node.create_publisher(NeighborData, NEIGHBOR_WIRE.topic(1), QOS)
        self.node.create_subscription(NeighborData, NEIGHBOR_WIRE.topic(0), self._mirror, QOS)
        self.node.create_subscription(Twist, "/agent_0/cmd_vel", self._on_cmd, 10)
        self.sent: dict[float, float] = {}  # velocity x -> wall time sent
        self.latencies: list[tuple[float, float]] = []  # (wall time sent, latency)
        self.commands: list[tuple[float, float]] = []
        self.silent = self.velocities = False
        self.odometry = True
        self.node.create_timer(0.02, self._publish_odom)
        self.node.create_timer(0.1, self._publish_velocity)
        self.spinner = Spinner(context, [self.node])

    def _publish_odom(self) -> None:
        if self.odometry:
            msg = Odometry()
            msg.pose.pose.orientation.w = 1.0
            self.odom.publish(msg)

    def _publish_velocity(self) -> None:
        if self.velocities:
            x = 0.05 + 1e-4 * len(self.sent)  # a value to know its answer by
            self.sent[round(0.5 * x, 9)] = time.monotonic()  # the controller's v = 0.5 u_x at yaw 0
            self.velocity.publish(SignedVector3(x=x))

    def _mirror(self, msg: NeighborData) -> None:
        if not self.silent:  # 2 m away, 1 m wanted: agent 0 is driven
            self.neighbor.publish(NeighborData(sender=1, round=msg.round, payload=[2.0, 0.0, 0.0]))

    def _on_cmd(self, msg: Twist) -> None:
        self.commands.append((msg.linear.x, msg.angular.z))
        sent = self.sent.get(round(msg.linear.x, 9))
        if sent is not None:
            self.latencies.append((sent, time.monotonic() - sent))

    def stop(self) -> None:
        self.spinner.stop()
        self.node.destroy_node()


@pytest.fixture
def agent0(context, executor):
    """Agent 0's guidance (on a timer, wall time) and controller in one executor, with
    agent 1 its only neighbour, and the robot stand-in."""
    common = [Parameter("agent_id", value=0)]
    guidance = make_guidance(
        namespace="agent_0",
        context=context,
        parameter_overrides=[
            *common,
            Parameter("N", value=2),
            Parameter("in_neigh", value=[1]),
            Parameter("out_neigh", value=[1]),
            Parameter("weights", value=[0.0, 1.0]),
            Parameter("update_frequency", value=RATE_HZ),
            Parameter("exchange_timeout_sec", value=WAIT_SEC),
        ],
    )
    controller = make_controller(namespace="agent_0", context=context, parameter_overrides=common)
    for node in (guidance, controller):
        executor.add_node(node)
    robot = Robot(context)
    yield guidance, controller, robot
    robot.stop()
    for node in (guidance, controller):
        node.destroy_node()


def inputs(guidance) -> int:
    return guidance.published["/agent_0/velocity"]


@pytest.mark.slow
def test_a_silent_neighbour_never_delays_the_controller_or_the_odometry(agent0, executor):
    """Until agent 0 holds (its neighbour's data older than the exchange's timeout) and
    after, the controller and the odometry callbacks in its process go on: a wait for
    the neighbour inside a callback (the blocking exchange) would show as a gap of the
    timeout's length."""
    guidance, controller, robot = agent0
    spin_until(executor, lambda: inputs(guidance) >= 10, 30.0, "rounds with agent 1 answering")
    assert not guidance.holding
    robot.silent, robot.velocities = True, True
    silent_since = time.monotonic()
    receipts = []  # when the controller's odometry callback ran
    while time.monotonic() - silent_since < 2 * WAIT_SEC:
        executor.spin_once(timeout_sec=0.02)
        at = controller.current_pose.received_at
        if not receipts or at != receipts[-1]:
            receipts.append(at)
    robot.velocities = False
    assert guidance.holding == {1}  # and the robot is told to stand: zero velocity
    gaps = np.diff(receipts)
    assert len(receipts) > 50 and gaps.max() < WAIT_SEC / 2, f"odometry gaps: {gaps.max():.2f} s"
    answered = [lat for sent, lat in robot.latencies if sent >= silent_since]
    assert len(answered) >= 20, "the controller did not answer velocities while the neighbour was silent"
    assert max(answered) < WAIT_SEC / 2, f"the controller answered {max(answered):.2f} s late"


def test_an_agent_whose_pose_goes_quiet_holds_and_its_robot_stops(agent0, executor):
    guidance, _, robot = agent0
    spin_until(executor, lambda: inputs(guidance) >= 10, 30.0, "rounds with agent 1 answering")
    assert any(v != 0.0 for v, _ in robot.commands), "the robot was never driven"
    robot.odometry = False
    spin_until(executor, lambda: guidance._pose_lost, 10.0, "the guidance to notice its pose is gone")
    count = len(robot.commands)
    spin_until(executor, lambda: len(robot.commands) > count + 2, 10.0, "commands while holding")
    assert robot.commands[-1] == (0.0, 0.0)
    robot.odometry = True
    spin_until(executor, lambda: not guidance._pose_lost, 10.0, "the guidance to resume")


def test_an_agent_told_to_stop_commands_zero(agent0, executor):
    """As its process going down does it (choirbot.ros.spin.run_nodes): ``stop_robot``,
    then no more spinning. The robot's last command is the zero."""
    _, controller, robot = agent0
    spin_until(executor, lambda: any(v != 0.0 for v, _ in robot.commands), 30.0, "a command that drives")
    count = len(robot.commands)
    controller.stop_robot()
    deadline = time.monotonic() + 10.0  # the robot's own thread takes it
    while (0.0, 0.0) not in robot.commands[count:] and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.2)  # whatever else was on its way
    assert robot.commands[-1] == (0.0, 0.0)


def test_the_watchdog_passes_commands_on_and_stops_the_robot_when_they_stop(context, executor):
    watchdog = CommandWatchdog(
        namespace="tb3",
        context=context,
        parameter_overrides=[Parameter("enable_stamped_cmd_vel", value=True), Parameter("timeout_sec", value=0.3)],
    )
    node = Node("agent", context=context)
    agent = node.create_publisher(SignedTwist, "/tb3/cmd_vel_agent", TEAM_QOS)
    received: list[tuple[float, float, float]] = []
    node.create_subscription(
        TwistStamped, "/tb3/cmd_vel", lambda m: received.append((time.monotonic(), m.twist.linear.x, 0.0)), 10
    )
    for n in (watchdog, node):
        executor.add_node(n)
    spin_until(executor, lambda: agent.get_subscription_count() and watchdog.publisher_.get_subscription_count(),
               10.0, "discovery")  # fmt: skip
    command = SignedTwist()  # as the agent's last node sends it (unsigned: no team key here)
    command.twist.linear.x = 0.1
    nan = SignedTwist()
    nan.twist.linear.x = math.nan
    for msg in (command, nan, command):
        agent.publish(msg)
    spin_until(executor, lambda: len(received) >= 2, 10.0, "the commands passed on")
    assert [x for _, x, _ in received[:2]] == [0.1, 0.1] and watchdog.counts["rejected"] == 1
    last = time.monotonic()
    spin_until(executor, lambda: len(received) >= 3, 10.0, "the stop")
    assert received[2][1] == 0.0 and received[2][0] - last >= 0.3 - 0.05
    assert watchdog.counts["stops"] == 1
    spin_until(executor, lambda: time.monotonic() > received[2][0] + 0.5, 5.0, "a while")
    assert len(received) == 3, "a stopped robot is told once"
    for n in (watchdog, node):
        executor.remove_node(n)
        n.destroy_node()


def test_the_watchdog_refuses_a_robot_a_zero_command_does_not_stop(context):
    with pytest.raises(ParameterError, match="cannot be stopped by a zero command"):
        CommandWatchdog(context=context, parameter_overrides=[Parameter("robot", value="double_integrator")])


def test_pose_sources_put_the_robot_in_the_shared_frame(context, executor):
    node = Node("agent", namespace="agent_3", context=context,
                parameter_overrides=[Parameter("pose_source", value="mocap")])  # fmt: skip
    odom_node = Node("agent_odom", namespace="agent_3", context=context,
                     parameter_overrides=[Parameter("start_pose", value=[1.0, 2.0, math.pi / 2])])  # fmt: skip
    by_mocap, by_odom = Pose(), Pose()
    subscribe_pose(node, by_mocap)
    subscribe_pose(odom_node, by_odom)
    source = Node("sources", context=context)
    mocap = source.create_publisher(PoseStamped, "/vrpn_mocap/agent_3/pose", qos_profile_sensor_data)
    odom = source.create_publisher(Odometry, "/agent_3/odom", 10)
    for n in (node, odom_node, source):
        executor.add_node(n)
    spin_until(executor, lambda: mocap.get_subscription_count() and odom.get_subscription_count(), 10.0, "discovery")
    for k in range(2):  # two poses 0.1 s apart, 0.02 m along x: 0.2 m/s forward
        msg = PoseStamped()
        msg.header.stamp.nanosec = 100_000_000 * k
        msg.pose.position.x, msg.pose.orientation.w = 0.02 * k, 1.0
        mocap.publish(msg)
        spin_until(executor, lambda k=k: by_mocap.stamp_ns == 100_000_000 * k, 10.0, "the mocap pose")
    np.testing.assert_allclose(by_mocap.velocity, [0.2, 0.0, 0.0], atol=1e-12)
    o = Odometry()  # 1 m ahead of where it booted, facing +y: in the shared frame (1, 3), yaw pi/2
    o.pose.pose.position.x, o.pose.pose.orientation.w = 1.0, 1.0
    odom.publish(o)
    spin_until(executor, lambda: by_odom.position is not None, 10.0, "the odometry")
    np.testing.assert_allclose(by_odom.position, [1.0, 3.0, 0.0], atol=1e-12)
    assert by_odom.yaw == pytest.approx(math.pi / 2)
    for n in (node, odom_node, source):
        executor.remove_node(n)
        n.destroy_node()


def test_an_unknown_pose_source_is_named(context):
    with pytest.raises(ParameterError, match="'pose_source' must be one of"):
        subscribe_pose(Node("x", context=context, parameter_overrides=[Parameter("pose_source", value="gps")]), Pose())

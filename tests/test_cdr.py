"""The hand-packed messages of choirbot.ros.cdr are what rclpy sends (the same length,
read back by rclpy as the same message: only the padding bytes, which rclpy leaves as
they were in memory, may differ), and the readers read what rclpy sends."""

from __future__ import annotations

import pytest
from choirbot_interfaces.msg import NeighborData
from geometry_msgs.msg import Twist, TwistStamped, Vector3
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from choirbot.core.unicycle import yaw_quaternion
from choirbot.ros import cdr


def same(data: bytes, msg) -> bool:
    """``data`` is ``msg`` on the wire."""
    return len(data) == len(serialize_message(msg)) and deserialize_message(data, type(msg)) == msg


@pytest.mark.parametrize("stamp_ns", [0, 1, 12_340_000_000, 2**31 * 10**9 - 1])
def test_clock(stamp_ns):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = cdr.split_ns(stamp_ns)
    assert same(cdr.clock_bytes(stamp_ns), msg)


def test_vector3_both_ways():
    msg = Vector3(x=1.5, y=-2.25, z=-0.0)
    data = cdr.vector3_bytes(1.5, -2.25, -0.0)
    assert same(data, msg)
    x, y, z = cdr.read_vector3(data)
    assert (x, y, z) == (1.5, -2.25, -0.0)


@pytest.mark.parametrize("stamped", [False, True])
def test_twist_both_ways(stamped):
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.21, -1.75
    msg = twist
    if stamped:
        msg = TwistStamped(twist=twist)
        msg.header.stamp.sec, msg.header.stamp.nanosec = 3, 450_000_000
    data = cdr.twist_bytes(0.21, -1.75, stamped, 3_450_000_000)
    assert same(data, msg)
    assert cdr.read_twist(data, stamped) == (0.21, -1.75)
    assert cdr.read_twist(serialize_message(msg), stamped) == (0.21, -1.75)


@pytest.mark.parametrize(
    ("frame", "child"), [("odom", "base_footprint"), ("agent_12/odom", "agent_12/base_footprint"), ("", "a")]
)
def test_odometry_both_ways(frame, child):
    qx, qy, qz, qw = yaw_quaternion(2.5)
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 10_000_000
    msg.header.frame_id, msg.child_frame_id = frame, child
    msg.pose.pose.position.x, msg.pose.pose.position.y = -1.25, 3.5
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = 0.2, 0.01, -0.5
    data = cdr.OdometryWriter(frame, child).pack(7_010_000_000, -1.25, 3.5, qz, qw, 0.2, 0.01, -0.5)
    assert same(data, msg)
    back = deserialize_message(data, Odometry)
    assert (back.header.frame_id, back.child_frame_id) == (frame, child)
    stamp, values = cdr.read_odometry(data)
    assert stamp == 7_010_000_000
    assert values.tolist() == [-1.25, 3.5, 0.0, qx, qy, qz, qw, 0.2, 0.01, 0.0, 0.0, 0.0, -0.5]


@pytest.mark.parametrize(
    ("shape", "payload"), [((), [1.0, 2.0, 3.0]), ((6,), [0.5] * 6), ((2, 3), list(range(6))), ((), []), ((1,), [7.0])]
)
def test_neighbor_data_both_ways(shape, payload):
    payload = [float(p) for p in payload]
    msg = NeighborData(sender=3, recipient=-1, round=2**40 + 5, shape=list(shape), payload=payload, sequence=2**60 + 9)
    msg.stamp.sec, msg.stamp.nanosec = 12, 340
    data = cdr.neighbor_data_bytes(3, -1, 2**40 + 5, 12_000_000_340, shape, payload, 2**60 + 9)
    assert same(data, msg)
    assert len(data) % 8 == 4 and data[-40:-32] == (2**60 + 9).to_bytes(8, "little")  # the trailer: last, always
    assert cdr.read_neighbor_data(data) == (3, -1, 2**40 + 5, shape, tuple(payload))


@pytest.mark.parametrize(("shape", "payload"), [((7, 2), list(range(14))), ((), []), ((3,), [1.0, -2.0, 0.5])])
def test_optimization_data_both_ways(shape, payload):
    from choirbot_interfaces.msg import OptimizationData

    payload = [float(p) for p in payload]
    msg = OptimizationData(sender=1, solve=4, start=2**33 + 7, round=2**40 + 5, newest=6, shape=list(shape),
                           payload=payload, sequence=11)  # fmt: skip
    msg.stamp.sec, msg.stamp.nanosec = 12, 340
    data = cdr.optimization_data_bytes(1, 4, 2**33 + 7, 2**40 + 5, 6, 12_000_000_340, shape, payload, 11)
    assert same(data, msg)
    assert cdr.read_optimization_data(data) == (1, 4, 2**33 + 7, 2**40 + 5, 6, shape, tuple(payload))


def test_the_task_and_optimisation_types_keep_every_field_on_the_wire():
    """ChoiRbot's task types by their names, and what a distributed solve exchanges."""
    from choirbot_interfaces.msg import OptimizationData, PositionTask, PositionTaskArray
    from choirbot_interfaces.srv import PositionTaskService, TaskCompletionService

    tasks = PositionTaskArray(tasks=[PositionTask(coordinates=[1.5, -2.0], id=1, seq_num=7)], all_tasks_count=4,
                              label=3)  # fmt: skip
    back = deserialize_message(serialize_message(tasks), PositionTaskArray)
    assert (back.tasks[0].coordinates.tolist(), back.tasks[0].id, back.tasks[0].seq_num) == ([1.5, -2.0], 1, 7)
    assert (back.all_tasks_count, back.label) == (4, 3)
    basis = OptimizationData(sender=2, solve=3, start=2**40 + 1, round=5, newest=4, shape=[2, 3],
                             payload=[0.0, 1.0, 2.5, 1.0, 0.0, 3.25])  # fmt: skip
    back = deserialize_message(serialize_message(basis), OptimizationData)
    assert (back.sender, back.solve, back.start, back.round, back.newest) == (2, 3, 2**40 + 1, 5, 4)
    assert back.shape.tolist() == [2, 3] and back.payload.tolist() == [0.0, 1.0, 2.5, 1.0, 0.0, 3.25]
    assert PositionTaskService.Request(agent_id=1).agent_id == 1
    assert TaskCompletionService.Request(agent_id=1, task_seq_num=7).task_seq_num == 7


@pytest.mark.parametrize(
    "state",
    [
        (1.5, -2.25, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0),
        (-3.0, 4.0, -2.9, 0.2, 0.0, -1.1, 0.0, 0.0),
        (0.1, 0.2, 1e-17, -0.0, 0.4, 0.0, 1.2, -0.3),
    ],
)
def test_a_group_s_state_gives_the_numbers_the_robot_s_odometry_gives(state):
    """A guidance fed from its group's TeamState (choirbot.ros.group_states) must see
    what the odometry would have carried, to the bit: the same trajectories."""
    from choirbot.ros.group_states import odometry_values

    x, y, yaw, v, vy, w, z, vz = state
    _, _, qz, qw = yaw_quaternion(yaw)  # as the simulator packs a robot's odometry
    data = cdr.OdometryWriter("odom", "base_footprint").pack(123_000_000, x, y, qz, qw, v, vy, w, z, vz)
    stamp, values = cdr.read_odometry(data)
    assert stamp == 123_000_000
    assert values.tobytes() == odometry_values(*state).tobytes()

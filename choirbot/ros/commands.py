"""Commands on the wire: each robot model's codec (:attr:`RobotModel.codec
<choirbot.core.robots.RobotModel.codec>`) reads, writes and zeroes its command, so that
the nodes on the way (controller, safety filter, watchdog, simulator) need not know
which robot they serve.

A unicycle's command is ``geometry_msgs/Twist``, or ``TwistStamped`` as a Jazzy
TurtleBot3 takes it (``turtlebot3_node``'s ``enable_stamped_cmd_vel``, true in
``turtlebot3_bringup/param/burger.yaml``; the stock Gazebo bridge does the same).
"""

from __future__ import annotations

from collections.abc import Sequence

from crazyflie_interfaces.msg import FullState
from geometry_msgs.msg import Twist, TwistStamped, Vector3
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from choirbot.core.references import resolved
from choirbot.core.robots import RobotModel
from choirbot.ros.cdr import read_twist, read_vector3, twist_bytes
from choirbot.ros.params import declare

#: The ROS parameter that chooses, named as turtlebot3_node names it.
STAMPED_PARAMETER = "enable_stamped_cmd_vel"


def declare_stamped(node: Node) -> bool:
    """The node's ``enable_stamped_cmd_vel`` (false: Twist, the default)."""
    return declare(node, STAMPED_PARAMETER, False, "cmd_vel is geometry_msgs/TwistStamped (else Twist)")


def twist_type(stamped: bool) -> type:
    return TwistStamped if stamped else Twist


def twist_message(v: float, w: float, stamped: bool, stamp_ns: int | None = None) -> bytes:
    """A command of (v m/s, w rad/s), serialized (:mod:`choirbot.ros.cdr`: publishers
    take it as they take the message); stamped with ``stamp_ns`` (the time of the data
    it was computed from), frame empty as teleop leaves it."""
    return twist_bytes(float(v), float(w), stamped, stamp_ns)


def twist_values(msg: Twist | TwistStamped) -> tuple[float, float]:
    """(v, w) of either type."""
    twist = msg.twist if isinstance(msg, TwistStamped) else msg
    return twist.linear.x, twist.angular.z


def full_state_values(msg: FullState) -> tuple[float, ...]:
    """A Crazyswarm2 full-state setpoint's position, velocity and acceleration (world
    frame): the nine numbers a flyer's world takes."""
    p, v, a = msg.pose.position, msg.twist.linear, msg.acc
    return p.x, p.y, p.z, v.x, v.y, v.z, a.x, a.y, a.z


class TwistCodec:
    """A unicycle's command: ``geometry_msgs/Twist`` (``TwistStamped`` when stamped),
    of which only ``linear.x`` (v, m/s) and ``angular.z`` (w, rad/s) carry anything;
    between an agent's nodes, a TwistStamped's signed twin."""

    twin_of = TwistStamped

    def __init__(self, model: RobotModel) -> None:
        self.model = model

    def kind(self, stamped: bool) -> type:
        return twist_type(stamped)

    def read(self, data: bytes, stamped: bool) -> tuple[float, ...]:
        """(v, w) of a serialized command (a twin reads as stamped)."""
        return read_twist(data, stamped)

    def pack(self, values: Sequence[float], stamped: bool, stamp_ns: int | None) -> bytes:
        return twist_message(values[0], values[1], stamped, stamp_ns)

    def zero(self, stamped: bool, stamp_ns: int | None) -> bytes:
        return twist_message(0.0, 0.0, stamped, stamp_ns)

    def standard(self, twin: bytes, stamped: bool) -> Twist | TwistStamped:
        """The command a twin's bytes carry, as the robot takes it."""
        msg = deserialize_message(twin, TwistStamped)  # a twin's fields come first
        return msg if stamped else msg.twist

    def values(self, msg: Twist | TwistStamped) -> tuple[float, ...]:
        return twist_values(msg)


class Vector3Codec:
    """A law's input, and an integrator's command: ``geometry_msgs/Vector3`` in the
    world frame, of the model's ``dims`` (in the plane, z is zero)."""

    twin_of = Vector3

    def __init__(self, model: RobotModel) -> None:
        self.model = model
        self.dims = model.dims

    def kind(self, stamped: bool) -> type:
        return Vector3

    def read(self, data: bytes, stamped: bool) -> tuple[float, ...]:
        return read_vector3(data)[: self.dims]

    def pack(self, values: Sequence[float], stamped: bool, stamp_ns: int | None) -> Vector3:
        return Vector3(x=float(values[0]), y=float(values[1]), z=float(values[2]) if self.dims == 3 else 0.0)

    def zero(self, stamped: bool, stamp_ns: int | None) -> Vector3:
        return Vector3()

    def standard(self, twin: bytes, stamped: bool) -> Vector3:
        return deserialize_message(twin, Vector3)

    def values(self, msg: Vector3) -> tuple[float, ...]:
        return msg.x, msg.y, msg.z


class FullStateCodec:
    """A Crazyflie's setpoint: Crazyswarm2's ``crazyflie_interfaces/FullState``. No zero
    stops a flyer: its watchdog lands it (:class:`choirbot.safety.watchdog.FlyerWatchdog`)."""

    twin_of = FullState

    def __init__(self, model: RobotModel) -> None:
        self.model = model

    def kind(self, stamped: bool) -> type:
        return FullState

    def read(self, data: bytes, stamped: bool) -> tuple[float, ...]:
        return full_state_values(deserialize_message(data, FullState))

    def standard(self, twin: bytes, stamped: bool) -> FullState:
        return deserialize_message(twin, FullState)

    def values(self, msg: FullState) -> tuple[float, ...]:
        return full_state_values(msg)


#: What a codec is: one of the above, or a user's class with their methods.
Codec = TwistCodec | Vector3Codec | FullStateCodec


def codec_for(model: RobotModel, topic: str) -> Codec:
    """The codec of what travels on ``topic`` to one of ``model``'s robots: its command,
    in its own codec (:attr:`~choirbot.core.robots.RobotModel.codec`), or a law's input
    (``velocity``, ``acceleration``), a Vector3."""
    return resolved(model.codec)(model) if topic == model.command_topic else Vector3Codec(model)

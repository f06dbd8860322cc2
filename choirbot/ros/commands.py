"""A unicycle's command on the wire: ``geometry_msgs/Twist``, or ``TwistStamped`` as a
Jazzy TurtleBot3 takes it (``turtlebot3_node``'s ``enable_stamped_cmd_vel``, true in
``turtlebot3_bringup/param/burger.yaml``; the stock Gazebo bridge does the same).
Only ``linear.x`` and ``angular.z`` carry anything."""

from __future__ import annotations

from crazyflie_interfaces.msg import FullState
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.node import Node

from choirbot.ros.cdr import twist_bytes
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

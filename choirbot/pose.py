"""The robot's pose as the guidance and controller see it, and how it is received."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from .errors import ParameterError
from .unicycle import yaw_from_quaternion


@dataclass
class Pose:
    """Latest pose; every field is None until the first valid message arrives.

    position (3,) m, orientation quaternion (4,) as x, y, z, w, velocity (3,) m/s and
    angular (3,) rad/s in the body frame, as nav_msgs/Odometry carries them.
    """

    position: np.ndarray | None = None
    orientation: np.ndarray | None = None
    velocity: np.ndarray | None = None
    angular: np.ndarray | None = None

    @property
    def yaw(self) -> float:
        """Heading (rad) in the odom frame."""
        if self.orientation is None:
            raise ValueError("no pose received yet")
        return yaw_from_quaternion(*self.orientation)


POSE_HANDLERS = ("pubsub",)


def pose_subscribe(
    handler: str,
    topic: str,
    node: Node,
    dest_pose: Pose,
    callback: Callable[[], None] | None = None,
    qos: QoSProfile | int = 10,
) -> Subscription:
    """Keep ``dest_pose`` up to date from a pose source.

    ``'pubsub'``: nav_msgs/Odometry on ``topic``. Messages holding NaN or inf are
    dropped (counted in ``node.rejected_poses`` and warned about, rate-limited).

    :raises ParameterError: for an unknown handler.
    """
    if handler not in POSE_HANDLERS:
        raise ParameterError(f"pose handler must be one of {POSE_HANDLERS}, got {handler!r}")
    node.rejected_poses = 0

    def on_odometry(msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        values = np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w, lin.x, lin.y, lin.z, ang.x, ang.y, ang.z])
        if not np.all(np.isfinite(values)):
            node.rejected_poses += 1
            node.get_logger().warning(
                f"dropped odometry with NaN/inf on {topic} ({node.rejected_poses} so far)",
                throttle_duration_sec=5.0,
            )
            return
        dest_pose.position = values[0:3]
        dest_pose.orientation = values[3:7]
        dest_pose.velocity = values[7:10]
        dest_pose.angular = values[10:13]
        if callback is not None:
            callback()

    return node.create_subscription(Odometry, topic, on_odometry, qos)

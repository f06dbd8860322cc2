"""The robot's pose as the guidance and controller see it, and how it is received."""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.errors import ParameterError


@dataclass
class Pose:
    """Latest pose; every field is None until the first valid message arrives.

    position (3,) m, orientation quaternion (4,) as x, y, z, w, velocity (3,) m/s and
    angular (3,) rad/s in the body frame, as nav_msgs/Odometry carries them; ``stamp_ns``
    is the message's header stamp (the simulator's step, on sim time).
    """

    position: np.ndarray | None = None
    orientation: np.ndarray | None = None
    velocity: np.ndarray | None = None
    angular: np.ndarray | None = None
    stamp_ns: int | None = None

    @property
    def yaw(self) -> float:
        """Heading (rad) in the odom frame."""
        if self.orientation is None:
            raise ValueError("no pose received yet")
        return yaw_from_quaternion(*self.orientation)

    @property
    def world_velocity(self) -> np.ndarray:
        """The linear velocity (3,) in the odom frame (odometry carries it in the body frame)."""
        if self.velocity is None:
            raise ValueError("no pose received yet")
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        vx, vy, vz = self.velocity
        return np.array([c * vx - s * vy, s * vx + c * vy, vz])


POSE_HANDLERS = ("pubsub",)


def read_odometry(data: bytes) -> tuple[int, np.ndarray]:
    """Stamp (ns) and the 13 values of a serialized nav_msgs/Odometry, as :class:`Pose`
    orders them: position, orientation (x, y, z, w), linear and angular velocity.

    Every robot's odometry is read by several nodes at every step; rclpy's conversion
    of the whole message (two 36-double covariances) costs about 10x this.
    """
    order = "<" if data[1] & 1 else ">"  # CDR encapsulation: little or big endian
    sec, nanosec, frame_len = struct.unpack_from(order + "iII", data, 4)
    at = 16 + frame_len  # past header.frame_id (its length counts the NUL)
    at += -(at - 4) % 4  # CDR aligns to the data's start, after the 4-byte encapsulation
    (child_len,) = struct.unpack_from(order + "I", data, at)
    at += 4 + child_len
    at += -(at - 4) % 8
    pose = struct.unpack_from(order + "7d", data, at)
    twist = struct.unpack_from(order + "6d", data, at + 8 * (7 + 36))
    return sec * 10**9 + nanosec, np.array(pose + twist)


def pose_subscribe(
    handler: str,
    topic: str,
    node: Node,
    dest_pose: Pose,
    callback: Callable[[], None] | None = None,
    qos: QoSProfile | int = 10,
) -> Subscription:
    """Keep ``dest_pose`` up to date from a pose source.

    ``'pubsub'``: nav_msgs/Odometry on ``topic`` (read serialized, see
    :func:`read_odometry`). Messages holding NaN or inf are dropped (counted in
    ``node.rejected_poses`` and warned about, rate-limited).

    :raises ParameterError: for an unknown handler.
    """
    if handler not in POSE_HANDLERS:
        raise ParameterError(f"pose handler must be one of {POSE_HANDLERS}, got {handler!r}")
    node.rejected_poses = 0

    def on_odometry(data: bytes) -> None:
        stamp_ns, values = read_odometry(data)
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
        dest_pose.stamp_ns = stamp_ns
        if callback is not None:
            callback()

    return node.create_subscription(Odometry, topic, on_odometry, qos, raw=True)

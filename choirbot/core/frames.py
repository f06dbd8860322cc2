"""Poses between frames: a robot's odometry into the team's shared frame, and
velocities from a stream of poses (motion capture gives poses only).

Plain numpy. A pose's 13 values are ordered as :class:`choirbot.ros.pose.Pose` and
nav_msgs/Odometry order them: position (3), orientation quaternion (x, y, z, w), linear
velocity (3) and angular velocity (3), both in the body frame.
"""

from __future__ import annotations

import numpy as np

from choirbot.core.unicycle import yaw_from_quaternion

#: Where an agent's pose comes from (ROS parameter ``pose_source``, scenario field of
#: the same name): its robot's odometry, motion capture, or the simulator's ground truth.
POSE_SOURCES = ("odom", "mocap", "ground_truth")
#: Where vrpn_mocap publishes a tracked body (``{name}``: the robot's namespace).
MOCAP_TOPIC = "/vrpn_mocap/{name}/pose"


def odometry_in_frame(values: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Odometry that began at zero where the robot stood at ``start`` (x, y, yaw in the
    shared frame), as a pose in the shared frame. Body-frame velocities are unchanged."""
    x0, y0, yaw0 = start
    c, s = np.cos(yaw0), np.sin(yaw0)
    out = np.array(values, dtype=float, copy=True)
    x, y = values[0], values[1]
    out[0], out[1] = x0 + c * x - s * y, y0 + s * x + c * y
    yaw = yaw_from_quaternion(*values[3:7]) + yaw0
    out[3:7] = (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2))
    return out


def velocities_between(before: tuple[float, ...], after: tuple[float, ...]) -> np.ndarray:
    """Linear (3: forward and sideways in the body frame, and up) and angular (3)
    velocity from two poses (stamp ns, x, y, yaw, and optionally z), as a robot's
    odometry reports them (a flyer's: its heading's frame, tilt left out)."""
    dt = (after[0] - before[0]) * 1e-9
    vx, vy = (after[1] - before[1]) / dt, (after[2] - before[2]) / dt
    vz = (after[4] - before[4]) / dt if len(after) > 4 else 0.0
    yaw = after[3]
    c, s = np.cos(yaw), np.sin(yaw)
    turn = np.angle(np.exp(1j * (after[3] - before[3]))) / dt  # wrapped to (-pi, pi]
    return np.array([c * vx + s * vy, -s * vx + c * vy, vz, 0.0, 0.0, turn])


Planar = tuple[float, float, float]  # x, y, yaw


def odometry_from_start(start: Planar, pose: Planar) -> Planar:
    """A planar pose (x, y, yaw) in the shared frame as odometry that began at zero at
    ``start`` reports it: the inverse of :func:`odometry_in_frame`."""
    x0, y0, yaw0 = start
    c, s = np.cos(yaw0), np.sin(yaw0)
    dx, dy = pose[0] - x0, pose[1] - y0
    yaw = float(np.angle(np.exp(1j * (pose[2] - yaw0))))
    return float(c * dx + s * dy), float(-s * dx + c * dy), yaw


def euler_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) of a rotation by ``yaw`` about z, then ``pitch`` about
    the new y, then ``roll`` about the new x (ROS's and pybullet's roll-pitch-yaw)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return (float(sr * cp * cy - cr * sp * sy), float(cr * sp * cy + sr * cp * sy),
            float(cr * cp * sy - sr * sp * cy), float(cr * cp * cy + sr * sp * sy))  # fmt: skip

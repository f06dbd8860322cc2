"""From a desired planar velocity to unicycle commands, within the robot's limits.

Plain numpy, Robotarium style (``rps.utilities.transformations``): a ``create_*``
factory checks its gains once and returns a map over arrays with one row per robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from choirbot.errors import ParameterError


@dataclass(frozen=True)
class UnicycleLimits:
    """Speed limits and wheel geometry of a differential-drive robot (SI units)."""

    max_linear: float  # m/s
    max_angular: float  # rad/s
    wheel_radius: float  # m
    wheel_separation: float  # m


#: TurtleBot3 Burger (ROBOTIS e-Manual; turtlebot3_node's limits).
BURGER = UnicycleLimits(max_linear=0.22, max_angular=2.84, wheel_radius=0.033, wheel_separation=0.160)

#: What the Burger's OpenCR firmware executes at most (61 rpm wheels of 0.033 m, 0.080 m
#: turning radius), below turtlebot3_node's limits.
BURGER_FIRMWARE = UnicycleLimits(max_linear=0.21, max_angular=2.63, wheel_radius=0.033, wheel_separation=0.160)
#: turtlebot3_node sends a command to the board as int32(100 v) and int32(100 w).
TURTLEBOT3_COMMAND_STEP = 0.01

#: Radius of the Burger's footprint (m): two robots closer than twice this overlap.
BURGER_FOOTPRINT_RADIUS_M = 0.105


class SiToUniMap:
    """What :func:`create_si_to_uni_map` returns: called with arrays, the map of a
    whole team; :meth:`one`, the same arithmetic for one robot in plain floats (a
    controller node maps one velocity per step, and numpy's cost per call on a row of
    one is ten times the arithmetic)."""

    def __init__(self, linear_gain: float, angular_gain: float, limits: UnicycleLimits, deadband: float) -> None:
        self.linear_gain, self.angular_gain, self.limits, self.deadband = linear_gain, angular_gain, limits, deadband

    def __call__(self, u: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        u = np.atleast_2d(np.asarray(u, dtype=float))
        yaw = np.atleast_1d(np.asarray(yaw, dtype=float))
        if u.shape[1] < 2 or u.shape[0] != yaw.shape[0]:
            raise ValueError(f"expected u of shape (N, 2 or 3) and yaw of shape (N,), got {u.shape} and {yaw.shape}")
        c, s = np.cos(yaw), np.sin(yaw)
        forward = c * u[:, 0] + s * u[:, 1]
        lateral = -s * u[:, 0] + c * u[:, 1]
        v = self.linear_gain * forward
        w = self.angular_gain * np.arctan2(lateral, forward) / (np.pi / 2)
        commands = clamp_unicycle(np.column_stack([v, w]), self.limits)
        commands[np.hypot(u[:, 0], u[:, 1]) <= self.deadband] = 0.0
        return commands

    def one(self, ux: float, uy: float, yaw: float) -> tuple[float, float]:
        """(v, w) for one robot's velocity (ux, uy) at heading ``yaw``: to the last bit
        what the team's map gives (numpy's functions, not math's: their arctan2 differ in
        the last bit for about one argument in twelve)."""
        if float(np.hypot(ux, uy)) <= self.deadband:
            return 0.0, 0.0
        c, s = float(np.cos(yaw)), float(np.sin(yaw))
        forward, lateral = c * ux + s * uy, -s * ux + c * uy
        v = self.linear_gain * forward
        w = self.angular_gain * float(np.arctan2(lateral, forward)) / (np.pi / 2)
        return clamp_command(v, w, self.limits)


def create_si_to_uni_map(
    *,
    linear_gain: float = 0.5,
    angular_gain: float = np.pi / 8,
    limits: UnicycleLimits = BURGER,
    deadband: float = 0.0,
) -> SiToUniMap:
    """Robotarium's single-integrator-to-unicycle map followed by the robot's clamps.

    For a heading t and desired velocity (ux, uy) in the world frame:
    ``v = k (cos t ux + sin t uy)`` and
    ``w = s atan2(-sin t ux + cos t uy, cos t ux + sin t uy) / (pi/2)``,
    i.e. w steers by the angle between the heading and u (ChoiRbot passed the world
    ux as the second atan2 argument, which is only right for t = 0).
    The defaults k = 0.5, s = pi/8 are ChoiRbot's. w does not shrink with |u|: a robot
    would turn in place on any input, however small, so a u with ``|u| <= deadband``
    maps to (0, 0).

    :param linear_gain: k (dimensionless).
    :param angular_gain: s (rad/s); |w| before clamping is at most 2 s.
    :param deadband: m/s; 0: none.
    :return: ``f(u, yaw) -> commands``: u of shape (N, 2) or (N, 3) (z ignored), yaw of
        shape (N,) in rad; commands of shape (N, 2) holding (v m/s, w rad/s).
    :raises ParameterError: for a non-positive or non-finite gain.
    """
    for name, value in (("linear_gain", linear_gain), ("angular_gain", angular_gain)):
        if not np.isfinite(value) or value <= 0:
            raise ParameterError(f"{name} must be a positive number, got {value}")
    if not (np.isfinite(deadband) and deadband >= 0):
        raise ParameterError(f"deadband must be 0 (none) or a positive speed in m/s, got {deadband}")
    return SiToUniMap(linear_gain, angular_gain, limits, deadband)


def clamp_unicycle(commands: np.ndarray, limits: UnicycleLimits = BURGER) -> np.ndarray:
    """Clip (v, w) rows to the robot's linear and angular speed limits."""
    out = np.array(commands, dtype=float, copy=True)
    np.clip(out[..., 0], -limits.max_linear, limits.max_linear, out=out[..., 0])
    np.clip(out[..., 1], -limits.max_angular, limits.max_angular, out=out[..., 1])
    return out


def clamp_command(v: float, w: float, limits: UnicycleLimits = BURGER) -> tuple[float, float]:
    """:func:`clamp_unicycle` of one (v, w), in plain floats."""
    v_max, w_max = limits.max_linear, limits.max_angular
    return min(max(v, -v_max), v_max), min(max(w, -w_max), w_max)


def quantize_command(v: float, w: float, step: float) -> tuple[float, float]:
    """(v, w) as a robot that takes whole multiples of ``step`` executes it: truncated
    toward zero, as C's int32 cast does in turtlebot3_node."""
    per_step = 1.0 / step  # 100 for the TurtleBot3: v * 100 as turtlebot3_node computes it
    return float(np.trunc(v * per_step) / per_step), float(np.trunc(w * per_step) / per_step)


def wheel_speeds(v: float, w: float, limits: UnicycleLimits = BURGER) -> tuple[float, float]:
    """Left and right wheel angular speeds (rad/s) of a differential drive."""
    half = limits.wheel_separation / 2
    return (v - w * half) / limits.wheel_radius, (v + w * half) / limits.wheel_radius


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) of a heading in the plane (a turn about z)."""
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Heading (rad) of a quaternion (x, y, z, w), for a robot moving in the plane."""
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))

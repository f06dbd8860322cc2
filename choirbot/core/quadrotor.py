"""Quadrotors: a Crazyflie 2.x's body and motors, and the cascaded controller a robot
runs on board (position and velocity, then attitude, then the motors), in plain numpy
(no rclpy, no pybullet: :mod:`sim_bridge.quadrotor_world` flies it).

The numbers are the Crazyflie 2.x's as gym-pybullet-drones models it
(``gym_pybullet_drones/assets/cf2x.urdf``, from Landry's and Förster's system
identifications): mass 0.027 kg, arm 0.0397 m, inertia diag(1.4e-5, 1.4e-5, 2.17e-5)
kg m^2, thrust ``kf w^2`` and drag torque ``km w^2`` per motor (w in rpm), kf =
3.16e-10 N/rpm^2, km = 7.94e-12 N m/rpm^2, thrust-to-weight 2.25.

The controller is geometric (Lee, Leok and McClamroch, 2010), as the Crazyflie's
Mellinger controller is: a position setpoint that a velocity command moves, a desired
acceleration from the position and velocity errors, the thrust along the body's z and
the attitude that points it there (tilt bounded), torques from the attitude and rate
errors, and each motor's thrust from the four through the X mixer, clamped to what a
motor gives.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

GRAVITY = 9.81  # m/s^2
#: The most downward acceleration the controller asks, as a share of g (thrust on, upright).
MAX_DESCENT = 0.7


@dataclass(frozen=True)
class QuadrotorParams:
    """A quadrotor's body and motors (SI units; motor speeds in rpm).

    Rotors ``i = 0..3`` sit at ``arm / sqrt(2) * (+-1, +-1)`` in the body frame (the X
    configuration: front right, back right, back left, front left; x forward, z up),
    spinning alternately, so that their drag torques about z are ``spin_i km w_i^2``.
    """

    mass: float
    arm: float
    inertia: tuple[float, float, float]
    kf: float
    km: float
    thrust_to_weight: float
    #: the body as pybullet collides it: a cylinder of this radius and height (m)
    radius: float
    height: float
    spin: tuple[int, int, int, int] = (-1, 1, -1, 1)

    @property
    def weight(self) -> float:
        return self.mass * GRAVITY

    @property
    def max_motor_thrust(self) -> float:
        """Each motor's most thrust (N): a quarter of ``thrust_to_weight`` times the weight."""
        return self.thrust_to_weight * self.weight / 4

    @property
    def max_rpm(self) -> float:
        return float(np.sqrt(self.max_motor_thrust / self.kf))

    @property
    def hover_rpm(self) -> float:
        """The motor speed at which the four carry the weight."""
        return float(np.sqrt(self.weight / (4 * self.kf)))

    @cached_property
    def rotors(self) -> np.ndarray:
        """The rotors' positions (4, 3) in the body frame (m)."""
        a = self.arm / np.sqrt(2)
        return np.array([[a, -a, 0.0], [-a, -a, 0.0], [-a, a, 0.0], [a, a, 0.0]])

    @cached_property
    def mixer(self) -> np.ndarray:
        """The map (4, 4) from the motors' thrusts to the collective thrust (N) and the
        body torques (N m) about x, y and z (computed once: the controller asks for it
        at every physics step)."""
        r = self.rotors
        return np.vstack([np.ones(4), r[:, 1], -r[:, 0], np.array(self.spin) * self.km / self.kf])


#: The Crazyflie 2.x (gym-pybullet-drones' cf2x: see the module docstring).
CRAZYFLIE = QuadrotorParams(
    mass=0.027,
    arm=0.0397,
    inertia=(1.4e-5, 1.4e-5, 2.17e-5),
    kf=3.16e-10,
    km=7.94e-12,
    thrust_to_weight=2.25,
    radius=0.06,
    height=0.025,
)


@dataclass(frozen=True)
class Gains:
    """The controller's gains: position (1/s^2) and velocity (1/s) errors to
    acceleration (12 and 5.6: a damping ratio of 0.8 at 3.5 rad/s), attitude (1/s^2) and
    rate (1/s) errors to angular acceleration; and the largest tilt it asks (rad)."""

    position: tuple[float, float, float] = (12.0, 12.0, 12.0)
    velocity: tuple[float, float, float] = (5.6, 5.6, 5.6)
    attitude: tuple[float, float, float] = (900.0, 900.0, 300.0)
    rate: tuple[float, float, float] = (50.0, 50.0, 30.0)
    max_tilt: float = np.radians(30.0)

    @cached_property
    def arrays(self) -> dict[str, np.ndarray]:
        """The gains as arrays, made once: the controller takes them at every physics step."""
        return {name: np.array(getattr(self, name)) for name in ("position", "velocity", "attitude", "rate")}


@dataclass
class Setpoint:
    """Where the controller takes the robot: a position (3,), the velocity it moves at
    and the acceleration it moves with (3, each: fed forward), and the heading (rad)."""

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0


@dataclass(frozen=True)
class Path:
    """A rest-to-rest move from ``start`` to ``goal`` (3,) over ``duration`` s from sim
    time ``t0``, of least jerk (a quintic in time, as a Crazyflie's high-level commander
    plans its ``takeoff``, ``land`` and ``go_to``); at rest at ``goal`` afterwards."""

    start: np.ndarray
    goal: np.ndarray
    t0: float
    duration: float

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at sim time ``t``."""
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        d, T = self.goal - self.start, self.duration
        return (self.start + d * (s**3 * (10 - 15 * s + 6 * s**2)), d * (30 * s**2 * (1 - s) ** 2) / T,
                d * (60 * s * (1 - s) * (1 - 2 * s)) / T**2)  # fmt: skip

    def done(self, t: float) -> bool:
        return t >= self.t0 + self.duration - 1e-9


@dataclass(frozen=True)
class BodyState:
    """A rigid body's state: position (3,), velocity (3,) in the world frame, rotation
    (3, 3) from the body to the world frame, angular velocity (3,) in the body frame."""

    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    rates: np.ndarray


def motor_thrusts(params: QuadrotorParams, gains: Gains, state: BodyState, setpoint: Setpoint) -> np.ndarray:
    """Each motor's thrust (4,), N, that takes ``state`` towards ``setpoint``, before the
    motors' limits (:func:`clamp_thrusts`)."""
    kp, kv = gains.arrays["position"], gains.arrays["velocity"]
    a = kp * (setpoint.position - state.position) + kv * (setpoint.velocity - state.velocity) + setpoint.acceleration
    horizontal = np.linalg.norm(a[:2])
    most = GRAVITY * np.tan(gains.max_tilt)  # the most a tilt up to max_tilt gives at hover
    if horizontal > most:
        a[:2] *= most / horizontal
    a[2] = max(a[2], -MAX_DESCENT * GRAVITY)  # never less than no thrust: the body stays upright
    force = params.mass * (a + np.array([0.0, 0.0, GRAVITY]))
    rotation = state.rotation
    thrust = max(float(force @ rotation[:, 2]), 0.0)
    z = force / np.linalg.norm(force) if np.linalg.norm(force) > 1e-9 else np.array([0.0, 0.0, 1.0])
    heading = np.array([np.cos(setpoint.yaw), np.sin(setpoint.yaw), 0.0])
    y = _cross(z, heading)
    y /= np.linalg.norm(y)
    desired = np.column_stack([_cross(y, z), y, z])
    e_r = _vee(desired.T @ rotation - rotation.T @ desired) / 2
    inertia = np.array(params.inertia)
    torque = inertia * (-gains.arrays["attitude"] * e_r - gains.arrays["rate"] * state.rates)
    torque += _cross(state.rates, inertia * state.rates)
    return np.linalg.solve(params.mixer, np.concatenate([[thrust], torque]))


def clamp_thrusts(params: QuadrotorParams, thrusts: np.ndarray) -> tuple[np.ndarray, bool]:
    """The thrusts within what each motor gives, [0, max_motor_thrust], and whether any
    was beyond it."""
    clamped = np.clip(thrusts, 0.0, params.max_motor_thrust)
    return clamped, bool(np.any(np.abs(clamped - thrusts) > 1e-12))


def wrench(params: QuadrotorParams, thrusts: np.ndarray) -> tuple[float, np.ndarray]:
    """The collective thrust (N) and body torques (3,), N m, of the motors' ``thrusts``."""
    w = params.mixer @ thrusts
    return float(w[0]), w[1:]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors (numpy's cross costs a tenth of a millisecond more a
    call, three calls a flyer a physics step)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _vee(m: np.ndarray) -> np.ndarray:
    """The vector of a skew-symmetric matrix."""
    return np.array([m[2, 1], m[0, 2], m[1, 0]])

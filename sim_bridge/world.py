"""A pybullet world of differential-drive robots, driven by (v, w) commands.

No rclpy here: :mod:`sim_bridge.simulator` wraps it in a ROS node. Every pybullet call
passes this world's client id, so several worlds can live in one process.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np
import pybullet as pb

from choirbot.core.integrators import unicycle_step
from choirbot.core.unicycle import (
    BURGER,
    BURGER_FOOTPRINT_RADIUS_M,
    UnicycleLimits,
    clamp_unicycle,
    wheel_speeds,
    yaw_from_quaternion,
)

WHEEL_TORQUE_NM = 0.1  # below what the tyres' friction carries, so wheels do not slip


@dataclass
class RobotState:
    """Pose in the world frame (ground truth), twist in the body frame (from the wheels)."""

    x: float
    y: float
    yaw: float
    v: float  # m/s, forward
    w: float  # rad/s


@dataclass
class _Robot:
    body: int
    left: int
    right: int


def urdf_path() -> str:
    return str(resources.files("sim_bridge") / "urdf" / "turtlebot3_burger.urdf")


class World:
    """What both kinds of world share: a pybullet client, robots by name, clamped commands.

    :param physics_dt_sec: step (s).
    :param limits: speed limits applied to every command.
    """

    def __init__(self, physics_dt_sec: float = 1 / 200, limits: UnicycleLimits = BURGER) -> None:
        self.dt = physics_dt_sec
        self.limits = limits
        self.clamped_commands = 0
        self._commands: dict[str, tuple[float, float]] = {}
        self._client = pb.connect(pb.DIRECT)

    @property
    def names(self) -> list[str]:
        return list(self._commands)

    def command(self, name: str) -> tuple[float, float]:
        """The (v, w) a robot is currently driven at, after clamping."""
        return self._commands[name]

    def _clamp(self, name: str, v: float, w: float) -> tuple[float, float]:
        clamped = clamp_unicycle(np.array([v, w]), self.limits)
        if clamped[0] != v or clamped[1] != w:
            self.clamped_commands += 1
        self._commands[name] = (float(clamped[0]), float(clamped[1]))
        return self._commands[name]

    def _check_new(self, name: str) -> None:
        if name in self._commands:
            raise ValueError(f"a robot named {name!r} already exists")

    def close(self) -> None:
        if pb.isConnected(self._client):
            pb.disconnect(self._client)


class DiffDriveWorld(World):
    """Robots on a flat floor, moved by their velocity-controlled wheels (``dynamic`` mode)."""

    def __init__(self, physics_dt_sec: float = 1 / 200, limits: UnicycleLimits = BURGER) -> None:
        super().__init__(physics_dt_sec, limits)
        self._robots: dict[str, _Robot] = {}
        pb.setGravity(0, 0, -9.81, physicsClientId=self._client)
        pb.setTimeStep(physics_dt_sec, physicsClientId=self._client)
        # 20 solver iterations instead of 50: wheel speeds still track commands within
        # 0.1 %, and a step of six robots costs 0.43 ms instead of 0.67.
        pb.setPhysicsEngineParameter(numSolverIterations=20, physicsClientId=self._client)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=self._client)
        self._floor = pb.createMultiBody(0, plane, physicsClientId=self._client)
        pb.changeDynamics(self._floor, -1, lateralFriction=1.0, physicsClientId=self._client)

    def add_robot(self, name: str, x: float, y: float, yaw: float) -> None:
        """Place a robot with its footprint at (x, y), heading ``yaw`` (rad)."""
        self._check_new(name)
        body = pb.loadURDF(
            urdf_path(),
            [x, y, 0.001],
            pb.getQuaternionFromEuler([0, 0, yaw]),
            physicsClientId=self._client,
        )
        joints = {
            pb.getJointInfo(body, k, physicsClientId=self._client)[1].decode(): k
            for k in range(pb.getNumJoints(body, physicsClientId=self._client))
        }
        left, right = joints["wheel_left_joint"], joints["wheel_right_joint"]
        for link in (left, right):
            pb.changeDynamics(body, link, lateralFriction=1.0, physicsClientId=self._client)
        pb.changeDynamics(body, joints["caster_back_joint"], lateralFriction=0.0, physicsClientId=self._client)
        self._robots[name] = _Robot(body, left, right)
        self.set_command(name, 0.0, 0.0)

    def set_command(self, name: str, v: float, w: float) -> tuple[float, float]:
        """Drive a robot at (v m/s, w rad/s), clamped to the limits; returns what is applied."""
        robot = self._robots[name]
        left, right = wheel_speeds(*self._clamp(name, v, w), self.limits)
        pb.setJointMotorControlArray(
            robot.body,
            [robot.left, robot.right],
            pb.VELOCITY_CONTROL,
            targetVelocities=[left, right],
            forces=[WHEEL_TORQUE_NM, WHEEL_TORQUE_NM],
            physicsClientId=self._client,
        )
        return self._commands[name]

    def step(self, steps: int = 1) -> None:
        for _ in range(steps):
            pb.stepSimulation(physicsClientId=self._client)

    def state(self, name: str) -> RobotState:
        """Pose from the physics engine; twist from the wheel speeds, as the robot's encoders see it."""
        robot = self._robots[name]
        pos, quat = pb.getBasePositionAndOrientation(robot.body, physicsClientId=self._client)
        (_, left, *_), (_, right, *_) = pb.getJointStates(
            robot.body, [robot.left, robot.right], physicsClientId=self._client
        )
        r, sep = self.limits.wheel_radius, self.limits.wheel_separation
        v, w = r * (left + right) / 2, r * (right - left) / sep
        return RobotState(float(pos[0]), float(pos[1]), yaw_from_quaternion(*quat), float(v), float(w))


class KinematicWorld(World):
    """Unicycles integrated exactly at every step (``kinematic`` mode, for large teams).

    No wheels and no contact dynamics: each robot is a cylinder of the footprint's
    radius that pybullet only places, so that collisions can still be queried.
    """

    def __init__(self, physics_dt_sec: float = 1 / 200, limits: UnicycleLimits = BURGER) -> None:
        super().__init__(physics_dt_sec, limits)
        self._poses: dict[str, np.ndarray] = {}
        self._bodies: dict[str, int] = {}
        self._shape = pb.createCollisionShape(
            pb.GEOM_CYLINDER, radius=BURGER_FOOTPRINT_RADIUS_M, height=0.19, physicsClientId=self._client
        )

    def add_robot(self, name: str, x: float, y: float, yaw: float) -> None:
        self._check_new(name)
        self._bodies[name] = pb.createMultiBody(
            0, self._shape, basePosition=[x, y, 0.095], physicsClientId=self._client
        )
        self._poses[name] = np.array([x, y, yaw], dtype=float)
        self._clamp(name, 0.0, 0.0)

    def set_command(self, name: str, v: float, w: float) -> tuple[float, float]:
        """Drive a robot at (v m/s, w rad/s), clamped to the limits; returns what is applied."""
        if name not in self._poses:
            raise KeyError(name)  # as DiffDriveWorld's: only spawned robots take commands
        return self._clamp(name, v, w)

    def step(self, steps: int = 1) -> None:
        names = self.names
        poses = np.array([self._poses[n] for n in names])
        commands = np.array([self._commands[n] for n in names])
        for _ in range(steps):
            poses = unicycle_step(poses, commands, self.dt)
        for name, pose in zip(names, poses, strict=True):
            self._poses[name] = pose
            pb.resetBasePositionAndOrientation(
                self._bodies[name], [pose[0], pose[1], 0.095], pb.getQuaternionFromEuler([0, 0, pose[2]]),
                physicsClientId=self._client,
            )  # fmt: skip

    def state(self, name: str) -> RobotState:
        x, y, yaw = self._poses[name]
        v, w = self._commands[name]
        return RobotState(float(x), float(y), float(yaw), v, w)

    def touching(self) -> list[tuple[str, str]]:
        """Pairs of robots whose footprints overlap (pybullet's closest points; static
        bodies get no contact points)."""
        names = self.names
        return [
            (a, b)
            for k, a in enumerate(names)
            for b in names[k + 1 :]
            if pb.getClosestPoints(self._bodies[a], self._bodies[b], 0.0, physicsClientId=self._client)
        ]


WORLDS = {"dynamic": DiffDriveWorld, "kinematic": KinematicWorld}

"""The simulator's worlds: differential-drive robots in pybullet, driven by (v, w)
commands, and integrators (points driven by a velocity or an acceleration) in numpy.

Every world implements :class:`World` and is built from the robot model it simulates
(the model names its worlds by the simulator's ``mode``: :attr:`RobotModel.worlds
<choirbot.core.robots.RobotModel.worlds>`), so a model's limits, footprint and body
are the model's own, never another's. No rclpy here: :mod:`sim_bridge.simulator`
wraps a world in a ROS node. Every pybullet call passes its world's client id, so
several worlds can live in one process.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import Protocol

import numpy as np
import pybullet as pb

from choirbot.core.integrators import unicycle_step
from choirbot.core.robots import RobotModel
from choirbot.core.unicycle import UnicycleLimits, clamp_command, wheel_speeds, yaw_from_quaternion

from .contacts import close_names, contact_pairs

WHEEL_TORQUE_NM = 0.1  # below what the tyres' friction carries, so wheels do not slip


@dataclass
class RobotState:
    """Pose in the world frame (ground truth), twist in the body frame (from the wheels)."""

    x: float
    y: float
    yaw: float
    v: float  # m/s, forward
    w: float  # rad/s
    vy: float = 0.0  # m/s, to the left (integrators; a unicycle has none)
    z: float = 0.0  # m, up (flyers)
    vz: float = 0.0  # m/s, up
    roll: float = 0.0  # rad
    pitch: float = 0.0  # rad


@dataclass
class _Robot:
    body: int
    left: int
    right: int


def urdf_path(model: RobotModel) -> str:
    """The file of a model's body (:attr:`RobotModel.urdf`)."""
    if model.urdf is None:
        raise ValueError(f"a {model.name} has no body file")
    return str(resources.files("sim_bridge") / "urdf" / model.urdf)


class World(Protocol):
    """What the simulator asks of a world: robots by name, placed, commanded (each
    command clamped to the model's limits, and counted when it is), stepped, read back,
    and checked for contact."""

    dt: float  # s, one step
    clamped_commands: int

    @property
    def names(self) -> list[str]: ...

    def add_robot(self, name: str, x: float, y: float, yaw: float) -> None: ...

    def set_command(self, name: str, *command: float) -> tuple[float, ...]:
        """Drive a robot by its command's numbers (a unicycle's (v, w), an integrator's
        (x, y), a flyer's full-state setpoint), clamped; returns what is applied."""
        ...

    def command(self, name: str) -> tuple[float, ...]: ...

    def stop(self, name: str) -> bool:
        """Command the robot to stop (the watchdog); whether that changed anything."""
        ...

    def step(self, steps: int = 1) -> None: ...

    def state(self, name: str) -> RobotState: ...

    def touching(self) -> list[tuple[str, str]]:
        """Pairs of robots in contact now."""
        ...

    def close(self) -> None: ...


class FlyingWorld(World, Protocol):
    """What the simulator also asks of a world of flyers (its port,
    :class:`sim_bridge.crazyswarm.CrazyswarmPort`, serves their takeoffs and landings)."""

    clamped_motors: int  # physics steps with a motor's thrust clamped
    time: float  # sim time (s)

    def takeoff(self, name: str, height: float, duration: float = 0.0) -> None: ...

    def land(self, name: str, height: float = 0.0, duration: float = 0.0) -> None: ...

    def go_to(self, name: str, goal: tuple[float, float, float], duration: float = 0.0, *,
              yaw: float | None = None, relative: bool = False) -> None: ...  # fmt: skip

    def phases(self, name: str) -> list[tuple[float, str]]:
        """The flight phases the robot went through: (sim time entered, phase)."""
        ...


def _wheels(model: RobotModel, world: str) -> UnicycleLimits:
    if model.wheels is None:
        raise ValueError(f"the {world} world drives differential-drive robots; a {model.name} has no wheels")
    return model.wheels


class UnicycleWorld:
    """What both unicycle worlds share: a pybullet client, robots by name, commands
    clamped to the model's wheels' limits.

    :param physics_dt_sec: step (s).
    :param model: the robot model (a differential-drive one).
    """

    def __init__(self, physics_dt_sec: float, model: RobotModel) -> None:
        self.dt = physics_dt_sec
        self.model = model
        self.limits = _wheels(model, type(self).__name__)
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
        clamped = clamp_command(float(v), float(w), self.limits)
        if clamped != (v, w):
            self.clamped_commands += 1
        self._commands[name] = clamped
        return clamped

    def _check_new(self, name: str) -> None:
        if name in self._commands:
            raise ValueError(f"a robot named {name!r} already exists")

    def stop(self, name: str) -> bool:
        """Command the robot to stop (the watchdog); whether that changed anything."""
        if self._commands[name] == (0.0, 0.0):
            return False
        self.set_command(name, 0.0, 0.0)
        return True

    def close(self) -> None:
        if pb.isConnected(self._client):
            pb.disconnect(self._client)


class DiffDriveWorld(UnicycleWorld):
    """Robots on a flat floor, moved by their velocity-controlled wheels (``dynamic`` mode)."""

    def __init__(self, physics_dt_sec: float, model: RobotModel) -> None:
        super().__init__(physics_dt_sec, model)
        self._urdf = urdf_path(model)
        self._robots: dict[str, _Robot] = {}
        self._names_by_body: dict[int, str] = {}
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
            self._urdf,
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
        self._names_by_body[body] = name
        self.set_command(name, 0.0, 0.0)

    def touching(self) -> list[tuple[str, str]]:
        """Pairs of robots with contact points after the last physics step."""
        return contact_pairs(self._client, self._names_by_body)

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


class KinematicWorld(UnicycleWorld):
    """Unicycles integrated exactly at every step (``kinematic`` mode, for large teams).

    No wheels and no contact dynamics: each robot is a cylinder of the footprint's
    radius that pybullet only places, so that collisions can still be queried.
    """

    def __init__(self, physics_dt_sec: float, model: RobotModel) -> None:
        super().__init__(physics_dt_sec, model)
        self._poses: dict[str, np.ndarray] = {}
        self._bodies: dict[str, int] = {}
        self._shape = pb.createCollisionShape(
            pb.GEOM_CYLINDER, radius=model.footprint_radius, height=0.19, physicsClientId=self._client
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
        """Pairs of robots whose footprints overlap: pybullet's closest points (static
        bodies get no contact points) for the pairs whose centres are close enough."""
        names = self.names
        xy = np.array([self._poses[n][:2] for n in names])
        return [
            (a, b)
            for a, b in close_names(names, xy, 2 * self.model.footprint_radius + 1e-3)
            if pb.getClosestPoints(self._bodies[a], self._bodies[b], 0.0, physicsClientId=self._client)
        ]


class IntegratorWorld:
    """Points driven by a velocity (``order`` 1, ChoiRbot's SingleIntegrator) or an
    acceleration (``order`` 2, its DoubleIntegrator) in the plane, integrated exactly
    for a command held over each step (but for a step in which a double integrator
    reaches its speed limit, where the position takes the mean of the two velocities);
    no physics engine. Commands are clamped to the
    model's speed (and acceleration) limits; a stopped double integrator brakes at its
    largest acceleration until it stands still.

    :param physics_dt_sec: step (s).
    :param model: the robot model (its order and limits).
    """

    def __init__(self, physics_dt_sec: float, model: RobotModel) -> None:
        self.dt = physics_dt_sec
        self.order = 2 if model.input == "acceleration" else 1
        self.model = model
        self.clamped_commands = 0
        self._index: dict[str, int] = {}
        self._position = np.zeros((0, 2))
        self._velocity = np.zeros((0, 2))
        self._command = np.zeros((0, 2))
        self._braking = np.zeros(0, dtype=bool)

    @property
    def names(self) -> list[str]:
        return list(self._index)

    def add_robot(self, name: str, x: float, y: float, yaw: float) -> None:
        """Place a robot at (x, y); a point has no heading, so ``yaw`` is not kept."""
        if name in self._index:
            raise ValueError(f"a robot named {name!r} already exists")
        self._index[name] = len(self._index)
        self._position = np.vstack([self._position, [x, y]])
        self._velocity = np.vstack([self._velocity, [0.0, 0.0]])
        self._command = np.vstack([self._command, [0.0, 0.0]])
        self._braking = np.append(self._braking, False)

    def command(self, name: str) -> tuple[float, float]:
        return tuple(float(c) for c in self._command[self._index[name]])

    def set_command(self, name: str, ux: float, uy: float) -> tuple[float, float]:
        """Drive a robot at a velocity (order 1) or an acceleration (order 2), in the
        world frame, clamped to the model's limit; returns what is applied."""
        k = self._index[name]
        limit = self.model.max_speed if self.order == 1 else self.model.max_acceleration
        norm = math.sqrt(ux * ux + uy * uy)  # as _clamp_rows, a number at a time: a command a robot
        if norm > limit:
            ux, uy = ux * (limit / norm), uy * (limit / norm)
            self.clamped_commands += 1
        self._command[k, 0], self._command[k, 1], self._braking[k] = ux, uy, False
        return ux, uy

    def stop(self, name: str) -> bool:
        k = self._index[name]
        if self.order == 1:
            changed = bool(np.any(self._command[k]))
            self._command[k] = 0.0
            return changed
        changed = not self._braking[k]
        self._braking[k] = True
        return changed

    def step(self, steps: int = 1) -> None:
        dt = self.dt
        for _ in range(steps):
            if self.order == 1:
                self._velocity = self._command.copy()
                self._position += dt * self._velocity
                continue
            a = self._command.copy()
            if self._braking.any():  # as hard as allowed, and no further than standing still
                brake = -self._velocity[self._braking] / dt
                a[self._braking] = _clamp_rows(brake, self.model.max_acceleration)
            v = self._velocity + dt * a
            over = np.linalg.norm(v, axis=1) > self.model.max_speed
            if over.any():  # the speed limit: the velocity is capped, the step uses the mean
                v[over] = _clamp_rows(v[over], self.model.max_speed)
            self._position += dt * (self._velocity + v) / 2
            self._velocity = v

    def state(self, name: str) -> RobotState:
        """Position, no heading (yaw 0: the body frame is the world frame), velocity."""
        k = self._index[name]
        (x, y), (vx, vy) = self._position[k], self._velocity[k]
        return RobotState(float(x), float(y), 0.0, float(vx), 0.0, float(vy))

    def touching(self) -> list[tuple[str, str]]:
        """Pairs of robots whose footprints (discs) overlap."""
        return close_names(self.names, self._position, 2 * self.model.footprint_radius)

    def close(self) -> None:
        """Nothing to release (the other worlds hold a pybullet client)."""


def _clamp_rows(u: np.ndarray, limit: float) -> np.ndarray:
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return np.where(norm > limit, u * (limit / np.maximum(norm, 1e-300)), u)

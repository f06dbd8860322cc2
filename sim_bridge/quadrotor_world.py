"""Quadrotors in pybullet: rigid bodies lifted by four rotors, each rotor's thrust and
drag torque from its motor (:mod:`choirbot.core.quadrotor`), under gravity, on a floor.

Each robot runs its on-board controller every physics step, as a Crazyflie runs its
own, towards the setpoint its phase gives it (:mod:`sim_bridge.flyers`); the controller
turns it into the four motors' thrusts, clamped to what a motor gives (and counted
when they are). A flyer crashes when it tilts past :data:`CRASH_TILT_RAD`, touches the
floor while flying, or touches another flyer in the air: its motors stop.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from choirbot.core.quadrotor import (
    CRAZYFLIE,
    BodyState,
    Gains,
    QuadrotorParams,
    clamp_thrusts,
    motor_thrusts,
    wrench,
)
from choirbot.core.robots import RobotModel

from .contacts import contact_pairs
from .flyers import CRASHED, FLYING, OPEN_LOOP, Flyer, FlyerPhases
from .world import RobotState

#: A flyer tilted further than this has crashed (rad).
CRASH_TILT_RAD = np.radians(75.0)


class QuadrotorWorld(FlyerPhases):
    """Quadrotors of one model (``mode`` ``rigid``), a :class:`~sim_bridge.world.FlyingWorld`:
    see the module docstring.

    :param physics_dt_sec: step (s); the controller runs every step (240 Hz or faster).
    :param model: the robot model (its speed limit; its body: :data:`CRAZYFLIE`).
    """

    def __init__(self, physics_dt_sec: float, model: RobotModel, params: QuadrotorParams = CRAZYFLIE,
                 gains: Gains | None = None) -> None:  # fmt: skip
        super().__init__(physics_dt_sec, model, params)
        self.gains = gains or Gains()
        self.clamped_motors = 0  # physics steps with a motor's thrust clamped
        self._motors: dict[str, np.ndarray] = {}  # open loop's thrusts (N), by flyer
        self._names_by_body: dict[int, str] = {}
        self._client = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, -9.81, physicsClientId=self._client)
        pb.setTimeStep(physics_dt_sec, physicsClientId=self._client)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=self._client)
        self._floor = pb.createMultiBody(0, plane, physicsClientId=self._client)
        self._rotors = params.rotors.tolist()  # where each rotor's thrust acts, as pybullet takes it
        self._shape = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=params.radius, height=params.height,
                                              physicsClientId=self._client)  # fmt: skip

    def add_robot(self, name: str, x: float, y: float, yaw: float) -> None:
        """Place a landed flyer on the floor at (x, y), heading ``yaw``."""
        c = self._client
        orientation = pb.getQuaternionFromEuler([0, 0, yaw])
        body = pb.createMultiBody(self.params.mass, self._shape, basePosition=[x, y, self.params.height / 2],
                                  baseOrientation=orientation, physicsClientId=c)  # fmt: skip
        pb.changeDynamics(body, -1, localInertiaDiagonal=list(self.params.inertia), linearDamping=0.0,
                          angularDamping=0.0, physicsClientId=c)  # fmt: skip
        self._add(name, body, x, y, yaw)
        self._names_by_body[body] = name

    def set_motors(self, name: str, thrusts: tuple[float, float, float, float]) -> None:
        """Hold the motors at these thrusts (N), its controller off (open loop: to check
        the body against its physics); ``land`` or ``takeoff`` take it back."""
        self._motors[name] = clamp_thrusts(self.params, np.array(thrusts, dtype=float))[0]
        self._enter(self._flyers[name], OPEN_LOOP)

    def step(self, steps: int = 1) -> None:
        for _ in range(steps):
            for name, flyer in self._flyers.items():
                self._control(name, flyer)
            pb.stepSimulation(physicsClientId=self._client)
            self.time += self.dt
            self._crash_touching(self.touching())

    def _control(self, name: str, flyer: Flyer) -> None:
        """One step of the flyer's phase and its on-board controller."""
        state = self._body(flyer)
        tilt = float(np.arccos(np.clip(state.rotation[2, 2], -1.0, 1.0)))
        down = flyer.phase == FLYING and self._grounded(flyer, state.position)
        if flyer.phase != CRASHED and (tilt > CRASH_TILT_RAD or down):
            self._enter(flyer, CRASHED)
        if flyer.phase == OPEN_LOOP:
            self._apply(flyer, state, self._motors[name])
        elif self._advance(flyer, state.position, state.velocity):
            thrusts, clamped = clamp_thrusts(self.params, motor_thrusts(self.params, self.gains, state, flyer.setpoint))
            self.clamped_motors += clamped
            self._apply(flyer, state, thrusts)

    def _apply(self, flyer: Flyer, state: BodyState, thrusts: np.ndarray) -> None:
        """Each rotor's thrust at the rotor, along the body's z; the drag torques about it."""
        c = self._client
        for rotor, f in zip(self._rotors, thrusts.tolist(), strict=True):
            pb.applyExternalForce(flyer.body, -1, [0.0, 0.0, f], rotor, pb.LINK_FRAME, physicsClientId=c)
        yaw_torque = wrench(self.params, thrusts)[1][2]
        pb.applyExternalTorque(flyer.body, -1, (state.rotation[:, 2] * yaw_torque).tolist(), pb.WORLD_FRAME,
                               physicsClientId=c)  # fmt: skip

    def _position(self, flyer: Flyer) -> np.ndarray:
        return np.array(pb.getBasePositionAndOrientation(flyer.body, physicsClientId=self._client)[0])

    def _grounded(self, flyer: Flyer, position: np.ndarray) -> bool:
        """On the floor: touching it, or within a millimetre of resting on it."""
        if pb.getContactPoints(flyer.body, self._floor, physicsClientId=self._client):
            return True
        return position[2] < self.params.height / 2 + 1e-3

    def _body(self, flyer: Flyer) -> BodyState:
        c = self._client
        position, quaternion = pb.getBasePositionAndOrientation(flyer.body, physicsClientId=c)
        velocity, angular = pb.getBaseVelocity(flyer.body, physicsClientId=c)
        rotation = np.array(pb.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
        return BodyState(np.array(position), np.array(velocity), rotation, rotation.T @ np.array(angular))

    def state(self, name: str) -> RobotState:
        """Pose and velocity from the physics engine; the body-frame forward and lateral
        speeds, as the other worlds give them."""
        flyer = self._flyers[name]
        s = self._body(flyer)
        roll, pitch, yaw = pb.getEulerFromQuaternion(
            pb.getBasePositionAndOrientation(flyer.body, physicsClientId=self._client)[1]
        )
        c, si = np.cos(yaw), np.sin(yaw)
        (vx, vy, vz), (x, y, z) = s.velocity, s.position
        return RobotState(float(x), float(y), float(yaw), float(c * vx + si * vy), float(s.rates[2]),
                          float(-si * vx + c * vy), float(z), float(vz), float(roll), float(pitch))  # fmt: skip

    def touching(self) -> list[tuple[str, str]]:
        """Pairs of flyers in contact after the last step."""
        return contact_pairs(self._client, self._names_by_body)

    def close(self) -> None:
        if pb.isConnected(self._client):
            pb.disconnect(self._client)

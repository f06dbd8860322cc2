"""Quadrotors in pybullet: rigid bodies lifted by four rotors, each rotor's thrust and
drag torque from its motor (:mod:`choirbot.core.quadrotor`), under gravity, on a floor.

Each robot runs its on-board controller every physics step, as a Crazyflie runs its
own. Its command is a full-state setpoint (Crazyswarm2's ``cmd_full_state``: a position
and a velocity, world frame), which moves on at its velocity until the next; the
controller turns it into the four motors' thrusts, clamped to what a motor gives (and
counted when they are). A flyer goes through phases: ``landed`` (motors off), ``taking off`` (to a
height), ``flying`` (commanded), ``landing``, and ``crashed`` (tilted past
:data:`CRASH_TILT_RAD`, on the floor while flying, or touching another flyer in the
air: motors off).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from choirbot.core.quadrotor import (
    CRAZYFLIE,
    BodyState,
    Gains,
    Path,
    QuadrotorParams,
    Setpoint,
    clamp_thrusts,
    motor_thrusts,
    wrench,
)
from choirbot.core.robots import RobotModel

from .world import RobotState, contact_pairs

#: A flyer tilted further than this has crashed (rad).
CRASH_TILT_RAD = np.radians(75.0)
#: Speeds of taking off and landing (m/s), and how close to its height a flyer that
#: takes off must come, and how slow, to be flying (m, m/s).
TAKEOFF_SPEED, LANDING_SPEED, ARRIVED_M, SETTLED_M_S = 0.5, 0.4, 0.02, 0.05
TAKEOFF_EASE = 2.0  # 1/s
LANDED, TAKING_OFF, FLYING, LANDING, CRASHED = "landed", "taking off", "flying", "landing", "crashed"
OPEN_LOOP = "open loop"  # motors held at given thrusts (set_motors)


@dataclass
class _Flyer:
    body: int
    setpoint: Setpoint
    phase: str = LANDED
    height: float = 0.0  # the takeoff's, or the landing's (where the motors stop)
    path: Path | None = None  # a takeoff's, landing's or go_to's with a duration
    command: np.ndarray = field(default_factory=lambda: np.zeros(9))  # the last setpoint: position, velocity, acc
    fresh: bool = False  # a setpoint not taken yet
    on_setpoints: bool = False  # flying on setpoints (not on a takeoff or go_to of its own)
    phases: list[tuple[float, str]] = field(default_factory=list)  # (sim time, phase entered)
    motors: np.ndarray = field(default_factory=lambda: np.zeros(4))  # open loop's thrusts, N


class QuadrotorWorld:
    """Quadrotors of one model (``mode`` ``rigid``), a :class:`~sim_bridge.world.FlyingWorld`:
    see the module docstring.

    :param physics_dt_sec: step (s); the controller runs every step (240 Hz or faster).
    :param model: the robot model (its speed limit; its body: :data:`CRAZYFLIE`).
    """

    def __init__(self, physics_dt_sec: float, model: RobotModel, params: QuadrotorParams = CRAZYFLIE,
                 gains: Gains | None = None) -> None:  # fmt: skip
        self.dt, self.model, self.params, self.gains = physics_dt_sec, model, params, gains or Gains()
        self.clamped_commands = 0
        self.clamped_motors = 0  # physics steps with a motor's thrust clamped
        self.time = 0.0
        self._flyers: dict[str, _Flyer] = {}
        self._names_by_body: dict[int, str] = {}
        self._client = pb.connect(pb.DIRECT)
        pb.setGravity(0, 0, -9.81, physicsClientId=self._client)
        pb.setTimeStep(physics_dt_sec, physicsClientId=self._client)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=self._client)
        self._floor = pb.createMultiBody(0, plane, physicsClientId=self._client)
        self._rotors = params.rotors.tolist()  # where each rotor's thrust acts, as pybullet takes it
        self._shape = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=params.radius, height=params.height,
                                              physicsClientId=self._client)  # fmt: skip

    @property
    def names(self) -> list[str]:
        return list(self._flyers)

    def add_robot(self, name: str, x: float, y: float, yaw: float) -> None:
        """Place a landed flyer on the floor at (x, y), heading ``yaw``."""
        if name in self._flyers:
            raise ValueError(f"a robot named {name!r} already exists")
        c = self._client
        z = self.params.height / 2
        orientation = pb.getQuaternionFromEuler([0, 0, yaw])
        body = pb.createMultiBody(self.params.mass, self._shape, basePosition=[x, y, z], baseOrientation=orientation,
                                  physicsClientId=c)  # fmt: skip
        pb.changeDynamics(body, -1, localInertiaDiagonal=list(self.params.inertia), linearDamping=0.0,
                          angularDamping=0.0, physicsClientId=c)  # fmt: skip
        self._flyers[name] = _Flyer(body, Setpoint(np.array([x, y, z]), yaw=yaw), phases=[(self.time, LANDED)])
        self._names_by_body[body] = name

    def takeoff(self, name: str, height: float, duration: float = 0.0) -> None:
        """Take off to ``height`` (m) where the flyer is, over ``duration`` s (0: at
        :data:`TAKEOFF_SPEED`, easing in); it is ``flying`` once there."""
        if not height > 0:
            raise ValueError(f"a takeoff height must be positive, got {height}")
        flyer = self._flyers[name]
        if flyer.phase == CRASHED:
            return
        flyer.height = height
        here = self._body(flyer).position
        flyer.setpoint.position = here.copy()
        self._enter(flyer, TAKING_OFF)
        flyer.path = Path(here, np.array([here[0], here[1], height]), self.time, duration) if duration > 0 else None

    def land(self, name: str, height: float = 0.0, duration: float = 0.0) -> None:
        """Descend where the flyer is, over ``duration`` s (0: at :data:`LANDING_SPEED`),
        to ``height`` (m); the motors stop once it is there, or down."""
        flyer = self._flyers[name]
        if flyer.phase in (TAKING_OFF, FLYING, OPEN_LOOP):
            here = self._body(flyer).position
            flyer.setpoint.position, flyer.height = here.copy(), max(height, 0.0)
            self._enter(flyer, LANDING)
            goal = np.array([here[0], here[1], min(flyer.height, here[2])])
            flyer.path = Path(here, goal, self.time, duration) if duration > 0 else None

    def go_to(self, name: str, goal: tuple[float, float, float], duration: float = 0.0, *,
              yaw: float | None = None, relative: bool = False) -> None:  # fmt: skip
        """Take a flying flyer's setpoint to ``goal`` (m; with ``relative``, from where
        its setpoint is) and heading ``yaw`` (rad; None: its own): over ``duration`` s,
        or at once (0: a step it settles to). A setpoint that comes meanwhile takes over."""
        flyer = self._flyers[name]
        if flyer.phase == FLYING:
            sp = flyer.setpoint
            start = sp.position.copy()
            end = start + goal if relative else np.array(goal, dtype=float)
            flyer.path = Path(start, end, self.time, duration) if duration > 0 else None
            sp.position, sp.velocity, sp.acceleration = end, np.zeros(3), np.zeros(3)
            sp.yaw = sp.yaw if yaw is None else float(yaw)
            flyer.fresh = flyer.on_setpoints = False

    def set_motors(self, name: str, thrusts: tuple[float, float, float, float]) -> None:
        """Hold the motors at these thrusts (N), its controller off (open loop: to check
        the body against its physics); ``land`` or ``takeoff`` take it back."""
        flyer = self._flyers[name]
        flyer.motors = clamp_thrusts(self.params, np.array(thrusts, dtype=float))[0]
        self._enter(flyer, OPEN_LOOP)

    def phase(self, name: str) -> str:
        return self._flyers[name].phase

    def phases(self, name: str) -> list[tuple[float, str]]:
        """The phases the flyer went through: (sim time entered, phase)."""
        return list(self._flyers[name].phases)

    def command(self, name: str) -> tuple[float, ...]:
        return tuple(float(c) for c in self._flyers[name].command)

    def set_command(self, name: str, *setpoint: float) -> tuple[float, ...]:
        """A full-state setpoint: position (m), velocity (m/s) and acceleration (m/s^2,
        zero if left out), world frame; the velocity clamped to the model's top speed
        (and counted). A flyer that is not ``flying`` ignores it (its takeoff or landing
        rules its setpoint). Returns what is applied."""
        u = np.zeros(9)
        if len(setpoint) not in (6, 9):
            raise ValueError(f"a full-state setpoint is a position, a velocity and an acceleration; got {setpoint}")
        u[: len(setpoint)] = setpoint
        speed = float(np.linalg.norm(u[3:6]))
        if speed > self.model.max_speed:
            u[3:6] *= self.model.max_speed / speed
            self.clamped_commands += 1
        flyer = self._flyers[name]
        if flyer.phase == FLYING:
            flyer.command, flyer.fresh, flyer.on_setpoints = u, True, True
        return tuple(float(c) for c in u)

    def stop(self, name: str) -> bool:
        """The watchdog: a flyer whose setpoints stop lands (one on a takeoff or a
        ``go_to`` of its own goes on). Whether that changed anything."""
        flyer = self._flyers[name]
        if not flyer.on_setpoints:
            return False
        self.land(name)
        return flyer.phase == LANDING

    def step(self, steps: int = 1) -> None:
        for _ in range(steps):
            for flyer in self._flyers.values():
                self._control(flyer)
            pb.stepSimulation(physicsClientId=self._client)
            self.time += self.dt
            for pair in self.touching():  # two flyers that touch have crashed (one onto the other, on landing)
                for name in pair:
                    if self._flyers[name].phase in (TAKING_OFF, FLYING, LANDING):
                        self._enter(self._flyers[name], CRASHED)

    def _control(self, flyer: _Flyer) -> None:
        """One step of the flyer's phase and its on-board controller."""
        state = self._body(flyer)
        sp, dt = flyer.setpoint, self.dt
        tilt = float(np.arccos(np.clip(state.rotation[2, 2], -1.0, 1.0)))
        down = flyer.phase == FLYING and self._grounded(flyer, state)
        if flyer.phase != CRASHED and (tilt > CRASH_TILT_RAD or down):
            self._enter(flyer, CRASHED)
        if flyer.phase in (LANDED, CRASHED):
            return
        if flyer.phase == OPEN_LOOP:
            self._apply(flyer, state, flyer.motors)
            return
        if flyer.phase == FLYING and flyer.fresh:  # a setpoint takes over from a go_to
            flyer.path = None
        if flyer.path is not None:
            sp.position, sp.velocity, sp.acceleration = flyer.path.at(self.time + dt)
        if flyer.phase == TAKING_OFF:
            if flyer.path is None:  # up at TAKEOFF_SPEED, slowing over the last metres (1 / TAKEOFF_EASE s)
                climb = min(TAKEOFF_SPEED, TAKEOFF_EASE * (flyer.height - sp.position[2]))
                sp.velocity = np.array([0.0, 0.0, climb])
                sp.position[2] = min(sp.position[2] + climb * dt, flyer.height)
            if abs(state.position[2] - flyer.height) < ARRIVED_M and np.linalg.norm(state.velocity) < SETTLED_M_S:
                sp.position[2] = flyer.height  # hovering there
                self._enter(flyer, FLYING)
        elif flyer.phase == FLYING:
            if flyer.fresh:
                sp.position, sp.velocity = flyer.command[:3].copy(), flyer.command[3:6].copy()
                sp.acceleration, flyer.fresh = flyer.command[6:].copy(), False
            if flyer.path is None:
                sp.position = sp.position + dt * sp.velocity + dt**2 / 2 * sp.acceleration
                sp.velocity = sp.velocity + dt * sp.acceleration
            elif flyer.path.done(self.time + dt):
                flyer.path = None  # holding at its goal
        elif flyer.phase == LANDING:
            if flyer.path is None:
                sp.velocity = np.array([0.0, 0.0, -LANDING_SPEED])
                sp.position[2] = max(sp.position[2] - LANDING_SPEED * dt, flyer.height)
            low = flyer.height > 0 and state.position[2] <= flyer.height + ARRIVED_M / 2
            if self._grounded(flyer, state) or low:  # motors off
                self._enter(flyer, LANDED)
                return
        thrusts, clamped = clamp_thrusts(self.params, motor_thrusts(self.params, self.gains, state, sp))
        self.clamped_motors += clamped
        self._apply(flyer, state, thrusts)

    def _apply(self, flyer: _Flyer, state: BodyState, thrusts: np.ndarray) -> None:
        """Each rotor's thrust at the rotor, along the body's z; the drag torques about it."""
        c = self._client
        for rotor, f in zip(self._rotors, thrusts.tolist(), strict=True):
            pb.applyExternalForce(flyer.body, -1, [0.0, 0.0, f], rotor, pb.LINK_FRAME, physicsClientId=c)
        yaw_torque = wrench(self.params, thrusts)[1][2]
        pb.applyExternalTorque(flyer.body, -1, (state.rotation[:, 2] * yaw_torque).tolist(), pb.WORLD_FRAME,
                               physicsClientId=c)  # fmt: skip

    def _grounded(self, flyer: _Flyer, state: BodyState) -> bool:
        """On the floor (``state``: the flyer's now): touching it, or within a millimetre of resting on it."""
        if pb.getContactPoints(flyer.body, self._floor, physicsClientId=self._client):
            return True
        return state.position[2] < self.params.height / 2 + 1e-3

    def _enter(self, flyer: _Flyer, phase: str) -> None:
        flyer.phase, flyer.path, flyer.on_setpoints = phase, None, False
        flyer.setpoint.acceleration = np.zeros(3)  # a setpoint's feed-forward is its own phase's
        flyer.phases.append((round(self.time, 9), phase))
        if phase == FLYING:  # hovering where it has come to, until a setpoint says otherwise
            flyer.setpoint.velocity, flyer.fresh = np.zeros(3), False

    def _body(self, flyer: _Flyer) -> BodyState:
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

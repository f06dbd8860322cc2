"""What every world of flyers shares: each flyer's flight phases and the setpoint they
give it, whatever flies it (a rigid body and its controller, or a point that follows
the setpoint exactly).

A flyer goes through phases: ``landed`` (motors off), ``taking off`` (to a height),
``flying`` (on setpoints, or on a ``go_to`` of its own), ``landing``, and ``crashed``
(motors off: how a flyer crashes is its world's). Its command is a full-state setpoint
(Crazyswarm2's ``cmd_full_state``: a position, a velocity and an acceleration, world
frame), which moves on at its velocity until the next.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from choirbot.core.quadrotor import CRAZYFLIE, Path, QuadrotorParams, Setpoint
from choirbot.core.robots import RobotModel

#: Speeds of taking off and landing (m/s), and how close to its height a flyer that
#: takes off must come, and how slow, to be flying (m, m/s).
TAKEOFF_SPEED, LANDING_SPEED, ARRIVED_M, SETTLED_M_S = 0.5, 0.4, 0.02, 0.05
TAKEOFF_EASE = 2.0  # 1/s
LANDED, TAKING_OFF, FLYING, LANDING, CRASHED = "landed", "taking off", "flying", "landing", "crashed"
OPEN_LOOP = "open loop"  # motors held at given thrusts (a rigid world's set_motors)


@dataclass
class Flyer:
    """One flyer's phase and setpoint; ``body`` is its world's handle of it."""

    body: Any
    setpoint: Setpoint
    phase: str = LANDED
    height: float = 0.0  # the takeoff's, or the landing's (where the motors stop)
    path: Path | None = None  # a takeoff's, landing's or go_to's with a duration
    command: np.ndarray = field(default_factory=lambda: np.zeros(9))  # the last setpoint: position, velocity, acc
    fresh: bool = False  # a setpoint not taken yet
    on_setpoints: bool = False  # flying on setpoints (not on a takeoff or go_to of its own)
    phases: list[tuple[float, str]] = field(default_factory=list)  # (sim time, phase entered)


class FlyerPhases:
    """The phases and setpoints of a world's flyers (see the module docstring); a world
    adds the bodies: :meth:`_position` and :meth:`_grounded` read them, and each step it
    calls :meth:`_advance` before it flies a flyer to its setpoint."""

    def __init__(self, physics_dt_sec: float, model: RobotModel, params: QuadrotorParams = CRAZYFLIE) -> None:
        self.dt, self.model, self.params = physics_dt_sec, model, params
        self.clamped_commands = 0
        self.time = 0.0
        self._flyers: dict[str, Flyer] = {}

    @property
    def names(self) -> list[str]:
        return list(self._flyers)

    def _add(self, name: str, body: Any, x: float, y: float, yaw: float) -> None:
        if name in self._flyers:
            raise ValueError(f"a robot named {name!r} already exists")
        z = self.params.height / 2
        self._flyers[name] = Flyer(body, Setpoint(np.array([x, y, z]), yaw=yaw), phases=[(self.time, LANDED)])

    def _position(self, flyer: Flyer) -> np.ndarray:
        """Where the flyer's body is (3,)."""
        raise NotImplementedError

    def _grounded(self, flyer: Flyer, position: np.ndarray) -> bool:
        """Whether the flyer, at ``position``, is on the floor."""
        raise NotImplementedError

    def takeoff(self, name: str, height: float, duration: float = 0.0) -> None:
        """Take off to ``height`` (m) where the flyer is, over ``duration`` s (0: at
        :data:`TAKEOFF_SPEED`, easing in); it is ``flying`` once there."""
        if not height > 0:
            raise ValueError(f"a takeoff height must be positive, got {height}")
        flyer = self._flyers[name]
        if flyer.phase == CRASHED:
            return
        flyer.height = height
        here = self._position(flyer)
        flyer.setpoint.position = here.copy()
        self._enter(flyer, TAKING_OFF)
        flyer.path = Path(here, np.array([here[0], here[1], height]), self.time, duration) if duration > 0 else None

    def land(self, name: str, height: float = 0.0, duration: float = 0.0) -> None:
        """Descend where the flyer is, over ``duration`` s (0: at :data:`LANDING_SPEED`),
        to ``height`` (m; one not below the flyer: the floor); the motors stop once it
        is there, or down."""
        flyer = self._flyers[name]
        if flyer.phase in (TAKING_OFF, FLYING, OPEN_LOOP):
            here = self._position(flyer)
            below = 0.0 < height < here[2] - ARRIVED_M
            flyer.setpoint.position, flyer.height = here.copy(), height if below else 0.0
            self._enter(flyer, LANDING)
            goal = np.array([here[0], here[1], min(flyer.height, here[2])])
            flyer.path = Path(here, goal, self.time, duration) if duration > 0 else None

    def go_to(self, name: str, goal: tuple[float, float, float], duration: float = 0.0, *,
              yaw: float | None = None, relative: bool = False) -> None:  # fmt: skip
        """Take a flying flyer's setpoint to ``goal`` (m) and heading ``yaw`` (rad; None:
        its own), or with ``relative`` by them from its setpoint: over ``duration`` s,
        or at once (0: a step it settles to). A setpoint that comes meanwhile takes over."""
        flyer = self._flyers[name]
        if flyer.phase == FLYING:
            sp = flyer.setpoint
            start = sp.position.copy()
            end = start + goal if relative else np.array(goal, dtype=float)
            flyer.path = Path(start, end, self.time, duration) if duration > 0 else None
            sp.position, sp.velocity, sp.acceleration = end, np.zeros(3), np.zeros(3)
            if yaw is not None:
                sp.yaw = sp.yaw + float(yaw) if relative else float(yaw)
            flyer.fresh = flyer.on_setpoints = False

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

    def _advance(self, flyer: Flyer, position: np.ndarray, velocity: np.ndarray) -> bool:
        """One step of the flyer's phase and its setpoint, given where its body is and
        how fast it goes: whether it is to fly to the setpoint (its motors on)."""
        if flyer.phase in (LANDED, CRASHED, OPEN_LOOP):
            return False
        sp, dt = flyer.setpoint, self.dt
        if flyer.phase == FLYING and flyer.fresh:  # a setpoint takes over from a go_to
            flyer.path = None
        if flyer.path is not None:
            sp.position, sp.velocity, sp.acceleration = flyer.path.at(self.time + dt)
        if flyer.phase == TAKING_OFF:
            if flyer.path is None:  # up at TAKEOFF_SPEED, slowing over the last metres (1 / TAKEOFF_EASE s)
                climb = min(TAKEOFF_SPEED, TAKEOFF_EASE * (flyer.height - sp.position[2]))
                sp.velocity = np.array([0.0, 0.0, climb])
                sp.position[2] = min(sp.position[2] + climb * dt, flyer.height)
            if abs(position[2] - flyer.height) < ARRIVED_M and np.linalg.norm(velocity) < SETTLED_M_S:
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
            low = flyer.height > 0 and position[2] <= flyer.height + ARRIVED_M / 2
            if self._grounded(flyer, position) or low:  # motors off
                self._enter(flyer, LANDED)
                return False
        return True

    def _crash_touching(self, pairs: list[tuple[str, str]]) -> None:
        """Two flyers in the air that touch have crashed (one onto the other, on landing)."""
        for pair in pairs:
            for name in pair:
                if self._flyers[name].phase in (TAKING_OFF, FLYING, LANDING):
                    self._enter(self._flyers[name], CRASHED)

    def _enter(self, flyer: Flyer, phase: str) -> None:
        flyer.phase, flyer.path, flyer.on_setpoints = phase, None, False
        flyer.setpoint.acceleration = np.zeros(3)  # a setpoint's feed-forward is its own phase's
        flyer.phases.append((round(self.time, 9), phase))
        if phase == FLYING:  # hovering where it has come to, until a setpoint says otherwise
            flyer.setpoint.velocity, flyer.fresh = np.zeros(3), False

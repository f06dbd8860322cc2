"""Flyers as points that follow their setpoints exactly (``mode`` ``kinematic``), for
large or fast runs: no rotors, no attitude, no physics engine.

Each step a flyer is where its setpoint is, moving as it moves (:mod:`sim_bridge.flyers`:
the same phases, takeoffs, landings and ``go_to`` paths as the rigid world's). A flyer
driven by accelerations (the full-state setpoints of
:class:`~choirbot.controller.FullStateController`, which integrates them) is so a
double integrator in 3-D, one driven by velocities a single integrator. Two flyers
whose bodies (the model's cylinder) overlap in the air have crashed, and so has one
flown into the floor; a crashed flyer drops to it.
"""

from __future__ import annotations

import numpy as np

from choirbot.core.quadrotor import CRAZYFLIE, QuadrotorParams
from choirbot.core.robots import RobotModel

from .flyers import CRASHED, FLYING, Flyer, FlyerPhases
from .world import RobotState


class PointFlyerWorld(FlyerPhases):
    """See the module docstring; a :class:`~sim_bridge.world.FlyingWorld`."""

    def __init__(self, physics_dt_sec: float, model: RobotModel, params: QuadrotorParams = CRAZYFLIE) -> None:
        super().__init__(physics_dt_sec, model, params)
        self.clamped_motors = 0  # no motors
        self._rest = params.height / 2  # a landed flyer's centre
        self._states: dict[str, np.ndarray] = {}  # position (3), velocity (3)

    def add_robot(self, name: str, x: float, y: float, yaw: float) -> None:
        """Place a landed flyer on the floor at (x, y), heading ``yaw``."""
        self._add(name, name, x, y, yaw)  # its body is its state, by name
        self._states[name] = np.array([x, y, self._rest, 0.0, 0.0, 0.0])

    def step(self, steps: int = 1) -> None:
        for _ in range(steps):
            for name, flyer in self._flyers.items():
                state = self._states[name]
                if self._advance(flyer, state[:3], state[3:]):
                    sp = flyer.setpoint
                    state[:3], state[3:] = sp.position, sp.velocity
                    if state[2] < self._rest:  # into the floor
                        state[2], state[5] = self._rest, 0.0
                        if flyer.phase == FLYING:  # as the rigid world's, it has crashed
                            self._enter(flyer, CRASHED)
                else:
                    state[2], state[3:] = self._rest, 0.0  # motors off: down, and still
            self.time += self.dt
            self._crash_touching(self.touching())

    def _position(self, flyer: Flyer) -> np.ndarray:
        return self._states[flyer.body][:3].copy()

    def _grounded(self, flyer: Flyer, position: np.ndarray) -> bool:
        return position[2] <= self._rest + 1e-9

    def state(self, name: str) -> RobotState:
        """Pose and velocity; the forward and lateral speeds in the heading's frame."""
        (x, y, z, vx, vy, vz), yaw = self._states[name], self._flyers[name].setpoint.yaw
        c, s = np.cos(yaw), np.sin(yaw)
        return RobotState(float(x), float(y), float(yaw), float(c * vx + s * vy), 0.0, float(-s * vx + c * vy),
                          float(z), float(vz))  # fmt: skip

    def touching(self) -> list[tuple[str, str]]:
        """Pairs of flyers whose bodies overlap: closer than two radii across, and than a
        body's height up or down."""
        names = list(self._states)
        if len(names) < 2:
            return []
        p = np.array([self._states[n][:3] for n in names])
        across = np.linalg.norm(p[:, None, :2] - p[None, :, :2], axis=2)
        up = np.abs(p[:, None, 2] - p[None, :, 2])
        i, j = np.nonzero(np.triu((across < 2 * self.params.radius) & (up < self.params.height), 1))
        return [tuple(sorted((names[a], names[b]))) for a, b in zip(i.tolist(), j.tolist(), strict=True)]

    def close(self) -> None:
        pass

"""Reference integrators: the team's closed loop in plain numpy, without ROS.

They are the yardstick for the ROS system (tests, benchmarks): the same law and the
same unicycle map, integrated with a fixed step.
"""

from __future__ import annotations

import numpy as np

from choirbot.core.formation import team_velocities
from choirbot.core.unicycle import SiToUniMap


def unicycle_step(poses: np.ndarray, commands: np.ndarray, dt: float) -> np.ndarray:
    """Advance unicycle poses (N, 3: x, y, yaw) under commands (N, 2: v, w) by dt seconds.

    Exact for constant (v, w) over the step (arc of a circle).
    """
    x, y, th = poses.T
    v, w = commands.T
    th_new = th + w * dt
    small = np.abs(w) < 1e-9
    w_safe = np.where(small, 1.0, w)
    dx = np.where(small, v * dt * np.cos(th), v / w_safe * (np.sin(th_new) - np.sin(th)))
    dy = np.where(small, v * dt * np.sin(th), -v / w_safe * (np.cos(th_new) - np.cos(th)))
    return np.column_stack([x + dx, y + dy, np.arctan2(np.sin(th_new), np.cos(th_new))])


def simulate_formation(
    poses: np.ndarray,
    distances: np.ndarray,
    gain: float,
    si_to_uni: SiToUniMap,
    *,
    duration_sec: float,
    control_period_sec: float = 0.01,
) -> np.ndarray:
    """Integrate the formation law on unicycles with a zero-order hold per control period.

    :return: poses over time, shape (steps + 1, N, 3).
    """
    steps = round(duration_sec / control_period_sec)
    out = np.empty((steps + 1, *poses.shape))
    out[0] = poses
    for k in range(steps):
        u = team_velocities(out[k, :, :2], distances, gain)
        out[k + 1] = unicycle_step(out[k], si_to_uni(u, out[k, :, 2]), control_period_sec)
    return out

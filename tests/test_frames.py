"""Poses between frames, and when a robot came to rest: plain numpy."""

import math

import numpy as np
import pytest

from choirbot.core.frames import odometry_from_start, odometry_in_frame, velocities_between
from choirbot.core.metrics import at_rest_since


def odometry(x: float, y: float, yaw: float) -> np.ndarray:
    values = np.zeros(13)
    values[0], values[1] = x, y
    values[5], values[6] = math.sin(yaw / 2), math.cos(yaw / 2)
    values[7] = 0.2  # forward speed: unchanged by the change of frame
    return values


@pytest.mark.parametrize("start", [(0.0, 0.0, 0.0), (1.0, 2.0, math.pi / 2), (-3.0, 0.5, -2.5)])
def test_odometry_from_the_start_pose_and_back(start):
    rng = np.random.default_rng(7)
    for x, y, yaw in rng.uniform(-3, 3, (20, 3)):
        relative = odometry_from_start(start, (x, y, yaw))
        shared = odometry_in_frame(odometry(*relative), np.array(start))
        np.testing.assert_allclose(shared[:2], [x, y], atol=1e-12)
        back = math.atan2(2 * shared[6] * shared[5], 1 - 2 * shared[5] ** 2)
        assert math.cos(back - yaw) == pytest.approx(1.0)
        assert shared[7] == 0.2


def test_the_start_pose_itself_is_zero_odometry():
    assert odometry_from_start((1.0, 2.0, 3.0), (1.0, 2.0, 3.0)) == (0.0, 0.0, 0.0)


def test_velocities_from_two_poses_are_in_the_body_frame_and_wrap_the_turn():
    # facing +y, moved 0.02 m along +y in 0.1 s: 0.2 m/s forward; yaw from 3.1 to -3.1 rad
    v = velocities_between((0, 0.0, 0.0, 3.1), (100_000_000, 0.0, 0.02, -3.1))
    assert v[5] == pytest.approx((2 * math.pi - 6.2) / 0.1)
    v = velocities_between((0, 0.0, 0.0, math.pi / 2), (100_000_000, 0.0, 0.02, math.pi / 2))
    np.testing.assert_allclose(v[:2], [0.2, 0.0], atol=1e-12)


def test_at_rest_since_ignores_noise_and_needs_the_robot_to_stay():
    times = np.arange(0, 3, 0.05)
    x = np.where(times < 1.0, 0.2 * times, 0.2)  # drives until t = 1, then stands
    noise = np.random.default_rng(1).normal(0, 0.0005, (len(times), 2))
    positions = np.column_stack([x, np.zeros_like(x)]) + noise
    assert at_rest_since(times, positions, 0.5) == pytest.approx(1.0, abs=0.051)
    assert at_rest_since(times, np.column_stack([0.2 * times, 0 * times]), 0.5) is None

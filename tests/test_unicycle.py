"""The single-integrator-to-unicycle map, its clamps and the wheel kinematics."""

import numpy as np
import pytest

from choirbot.core.unicycle import (
    BURGER,
    clamp_unicycle,
    create_si_to_uni_map,
    quantize_command,
    wheel_speeds,
    yaw_from_quaternion,
)
from choirbot.errors import ParameterError

K, S = 0.5, np.pi / 8


@pytest.fixture
def si_to_uni():
    return create_si_to_uni_map(linear_gain=K, angular_gain=S)


def test_aligned_input_drives_straight(si_to_uni):
    ((v, w),) = si_to_uni(np.array([[0.2, 0.0]]), np.array([0.0]))
    assert v == pytest.approx(K * 0.2)
    assert w == pytest.approx(0.0)


def test_heading_is_used_in_both_atan2_arguments(si_to_uni):
    # Facing +y and asked to go +y: no turn. ChoiRbot's atan2(..., ux) would see
    # atan2(1, 0) = pi/2 here and turn at full rate.
    ((v, w),) = si_to_uni(np.array([[0.0, 0.2]]), np.array([np.pi / 2]))
    assert v == pytest.approx(K * 0.2)
    assert w == pytest.approx(0.0, abs=1e-12)


def test_sideways_input_turns_without_driving(si_to_uni):
    ((v, w),) = si_to_uni(np.array([[0.0, 1.0]]), np.array([0.0]))  # u to the left
    assert v == pytest.approx(0.0, abs=1e-12)
    assert w == pytest.approx(S)  # s * (pi/2) / (pi/2)
    ((v, w),) = si_to_uni(np.array([[0.0, -1.0]]), np.array([0.0]))
    assert w == pytest.approx(-S)


def test_input_behind_reverses_and_turns_hard(si_to_uni):
    ((v, w),) = si_to_uni(np.array([[-0.1, 0.01]]), np.array([0.0]))
    assert v == pytest.approx(-K * 0.1)
    assert w == pytest.approx(S * np.arctan2(0.01, -0.1) / (np.pi / 2))


def test_large_inputs_are_clamped_to_the_burger():
    fast = create_si_to_uni_map(linear_gain=10.0, angular_gain=10.0)
    cmds = fast(np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0]]), np.zeros(3))
    assert cmds[0, 0] == pytest.approx(BURGER.max_linear)
    assert cmds[1, 1] == pytest.approx(BURGER.max_angular)
    assert cmds[2, 0] == pytest.approx(-BURGER.max_linear)
    assert np.all(np.abs(cmds[:, 1]) <= 2.84)


def test_clamp_leaves_commands_within_limits_alone():
    np.testing.assert_array_equal(clamp_unicycle(np.array([0.1, -1.0])), [0.1, -1.0])
    np.testing.assert_array_equal(clamp_unicycle(np.array([0.5, -4.0])), [0.22, -2.84])


def test_bad_gain_is_named():
    with pytest.raises(ParameterError, match="linear_gain"):
        create_si_to_uni_map(linear_gain=0.0)


def test_wheel_speeds():
    left, right = wheel_speeds(0.22, 0.0)
    assert left == right == pytest.approx(0.22 / 0.033)
    left, right = wheel_speeds(0.0, 1.0)  # spin: wheels at -+0.08 m/s
    assert right == pytest.approx(0.08 / 0.033)
    assert left == pytest.approx(-right)


def test_yaw_from_quaternion():
    assert yaw_from_quaternion(0, 0, np.sin(0.4), np.cos(0.4)) == pytest.approx(0.8)


def test_a_negligible_input_stops_the_robot_instead_of_turning_it():
    u = np.array([[0.004, 0.003], [0.0, 0.0], [0.0, 0.006]])  # |u| 0.005, 0, 0.006
    plain = create_si_to_uni_map()(u, np.zeros(3))
    assert plain[2, 1] > 0.3  # Robotarium's map turns hard on a tiny sideways input
    banded = create_si_to_uni_map(deadband=0.005)(u, np.zeros(3))
    np.testing.assert_array_equal(banded[:2], 0.0)
    np.testing.assert_array_equal(banded[2], plain[2])
    with pytest.raises(ParameterError, match="deadband"):
        create_si_to_uni_map(deadband=-1.0)


def test_commands_are_truncated_as_turtlebot3_node_sends_them():
    # int32(v * 100), as C truncates: 0.29 * 100 is 28.999999999999996
    assert quantize_command(0.29, -0.075, 0.01) == (0.28, -0.07)
    assert quantize_command(0.2, 2.84, 0.01) == (0.2, 2.84)
    assert quantize_command(0.004, -0.009, 0.01) == (0.0, 0.0)


def test_one_robot_at_a_time_is_the_team_map():
    """What a controller node calls (plain floats) is the team's map, row by row."""
    rng = np.random.default_rng(3)
    u, yaw = rng.uniform(-0.5, 0.5, (200, 2)), rng.uniform(-4, 4, 200)
    u[:5] *= 0.001  # inside the deadband
    to_uni = create_si_to_uni_map(deadband=0.005)
    rows = np.array([to_uni.one(ux, uy, t) for (ux, uy), t in zip(u, yaw, strict=True)])
    np.testing.assert_array_equal(rows, to_uni(u, yaw))  # to the last bit
    assert (rows[:5] == 0).all() and (rows[5:] != 0).any(axis=1).all()

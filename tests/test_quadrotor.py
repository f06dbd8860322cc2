"""A Crazyflie in the pybullet world, judged by its published physics and by what its
controller must do: the body against Newton's laws for given motor thrusts, the
motors' numbers against the Crazyflie's, a hover at 1 m, a 1 m step, takeoff and
landing, motor limits clamped and counted, a crash named."""

from __future__ import annotations

import numpy as np
import pytest

from choirbot.core.quadrotor import CRAZYFLIE, GRAVITY, BodyState, Gains, Setpoint, motor_thrusts, wrench
from choirbot.core.robots import RobotModel
from sim_bridge.quadrotor_world import CRASHED, FLYING, LANDED, QuadrotorWorld

DT = 1 / 240
MODEL = RobotModel("crazyflie", input="velocity", command_topic="velocity", max_speed=1.0, footprint_radius=0.06,
                   modes=("rigid",))  # fmt: skip


@pytest.fixture
def world():
    w = QuadrotorWorld(DT, MODEL)
    w.add_robot("cf", 0.0, 0.0, 0.0)
    yield w
    w.close()


def fly(world: QuadrotorWorld, seconds: float) -> np.ndarray:
    """Step for ``seconds``; each step's (t, x, y, z)."""
    out = []
    for _ in range(round(seconds / DT)):
        world.step()
        s = world.state("cf")
        out.append((world.time, s.x, s.y, s.z))
    return np.array(out)


def test_the_motors_numbers_are_the_crazyflies():
    # hover: four motors carry m g; top speed from the thrust-to-weight ratio (gym-pybullet-drones' cf2x)
    assert CRAZYFLIE.hover_rpm == pytest.approx(np.sqrt(0.027 * 9.81 / (4 * 3.16e-10)))
    assert CRAZYFLIE.max_rpm == pytest.approx(1.5 * CRAZYFLIE.hover_rpm)  # sqrt(2.25)
    thrust, torque = wrench(CRAZYFLIE, np.full(4, CRAZYFLIE.weight / 4))
    assert thrust == pytest.approx(CRAZYFLIE.weight) and np.allclose(torque, 0.0)
    # one front motor more: it rolls (right side down), pitches nose down, and yaws by its drag
    _, torque = wrench(CRAZYFLIE, np.array([1e-3, 0, 0, 0]))  # front right
    assert torque[0] < 0 and torque[1] < 0 and torque[2] == pytest.approx(-1e-3 * 7.94e-12 / 3.16e-10)


def test_the_body_moves_as_newton_says_for_given_thrusts(world):
    world.takeoff("cf", 1.0)
    fly(world, 4.0)
    z0, t = world.state("cf").z, 0.25
    world.set_motors("cf", [0.1] * 4)  # 0.4 N against 0.265 N of weight: climbs at (4 f - m g) / m
    fly(world, t)
    s = world.state("cf")
    expected = (0.4 - CRAZYFLIE.weight) / CRAZYFLIE.mass
    assert s.vz == pytest.approx(expected * t, rel=0.02)
    assert s.z - z0 == pytest.approx(expected * t**2 / 2, rel=0.05)
    # the drag torques of unequal pairs: yaw acceleration tau_z / I_zz, no roll or pitch
    world.set_motors("cf", [0.07, 0.06, 0.07, 0.06])
    fly(world, t)
    s = world.state("cf")
    tau_z = 2 * 7.94e-12 / 3.16e-10 * (0.06 - 0.07)
    assert s.w == pytest.approx(tau_z / 2.17e-5 * t, rel=0.02)
    assert abs(s.roll) < 1e-6 and abs(s.pitch) < 1e-6


def test_it_takes_off_hovers_at_1_m_within_2_cm_for_10_s_and_lands(world):
    world.takeoff("cf", 1.0)
    fly(world, 5.0)
    assert world.phase("cf") == FLYING
    track = fly(world, 10.0)
    assert np.linalg.norm(track[:, 1:] - [0.0, 0.0, 1.0], axis=1).max() < 0.02
    world.land("cf")
    fly(world, 4.0)
    assert [phase for _, phase in world.phases("cf")] == ["landed", "taking off", "flying", "landing", "landed"]
    assert world.state("cf").z == pytest.approx(CRAZYFLIE.height / 2, abs=2e-3)


def test_a_1_m_step_settles_within_2_s_with_little_overshoot(world):
    world.takeoff("cf", 1.0)
    fly(world, 5.0)
    world.go_to("cf", (1.0, 0.0, 1.0))
    track = fly(world, 3.0)
    x = track[:, 1]
    assert x.max() - 1.0 < 0.2  # at most 20 % overshoot (it is under 1 %)
    outside = np.flatnonzero(np.abs(x - 1.0) > 0.05)
    assert track[outside[-1], 0] - track[0, 0] < 2.0  # within 5 % for good inside 2 s
    assert np.abs(track[:, 3] - 1.0).max() < 0.02  # its height kept meanwhile


def test_commands_past_the_limits_are_clamped_and_counted(world):
    world.takeoff("cf", 1.0)
    fly(world, 4.0)
    assert world.set_command("cf", 0.0, 0.0, 1.0, 3.0, 0.0, 4.0) == pytest.approx((0, 0, 1, 0.6, 0, 0.8, 0, 0, 0))
    assert world.clamped_commands == 1
    world.go_to("cf", (0.0, 0.0, 3.0))  # 2 m up at once: more than 2.25 times its weight asked
    fly(world, 3.0)
    assert world.clamped_motors > 0 and world.phase("cf") == FLYING
    assert world.state("cf").z == pytest.approx(3.0, abs=0.02)
    world.go_to("cf", (4.0, 0.0, 3.0))  # 4 m aside: the tilt stays within its bound
    pitches = []
    for _ in range(240):
        world.step()
        pitches.append(abs(world.state("cf").pitch))
    assert max(pitches) < Gains().max_tilt + np.radians(5)


def test_a_flyer_flipped_over_has_crashed_and_its_motors_stop(world):
    world.takeoff("cf", 1.0)
    fly(world, 4.0)
    world.set_motors("cf", [0.0, 0.0, 0.12, 0.12])  # the left pair only: it rolls over
    fly(world, 0.5)
    world.takeoff("cf", 1.0)  # a crashed flyer does not take off again
    assert world.phase("cf") == CRASHED
    fly(world, 2.0)
    assert world.state("cf").z < 0.1  # it fell


def test_the_watchdog_lands_a_flyer_whose_commands_stop(world):
    world.takeoff("cf", 1.0)
    fly(world, 4.0)
    world.set_command("cf", 0.0, 0.0, 1.0, 0.3, 0.0, 0.0)
    fly(world, 1.0)
    assert world.state("cf").x == pytest.approx(0.3, abs=0.02)  # the setpoint moved on at its velocity
    assert world.stop("cf")
    fly(world, 4.0)
    assert world.phase("cf") == LANDED and world.state("cf").z < 0.02


def test_the_controller_holds_a_level_hover_with_the_weight_shared():
    state = BodyState(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.eye(3), np.zeros(3))
    thrusts = motor_thrusts(CRAZYFLIE, Gains(), state, Setpoint(np.array([0.0, 0.0, 1.0])))
    assert thrusts == pytest.approx(np.full(4, CRAZYFLIE.mass * GRAVITY / 4))

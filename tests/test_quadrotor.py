"""A Crazyflie in the pybullet world, judged by its published physics and by what its
controller must do: the body against Newton's laws for given motor thrusts, the
motors' numbers against the Crazyflie's, a hover at 1 m, a 1 m step, takeoff and
landing, motor limits clamped and counted, a crash named."""

from __future__ import annotations

import numpy as np
import pytest

from choirbot.core.landing import stacked
from choirbot.core.quadrotor import CRAZYFLIE, GRAVITY, BodyState, Gains, Path, Setpoint, motor_thrusts, wrench
from choirbot.core.robots import RobotModel
from sim_bridge.flyers import CRASHED, FLYING, LANDED
from sim_bridge.point_flyers import PointFlyerWorld
from sim_bridge.quadrotor_world import QuadrotorWorld

DT = 1 / 240
MODEL = RobotModel("crazyflie", input="velocity", command_topic="velocity", max_speed=1.0, footprint_radius=0.06,
                   worlds={"rigid": QuadrotorWorld})  # fmt: skip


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


def test_a_flyer_on_its_own_takeoff_or_go_to_is_not_landed_by_the_watchdog(world):
    world.takeoff("cf", 1.0)
    fly(world, 4.0)
    assert not world.stop("cf")  # hovering where its takeoff ended, as a Crazyflie's high-level commander does
    world.set_command("cf", 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    world.go_to("cf", (0.5, 0.0, 1.0), 1.0)  # a go_to takes over from the setpoints
    assert not world.stop("cf") and world.phase("cf") == FLYING


def test_a_path_moves_from_rest_to_rest_with_its_own_derivatives():
    path = Path(np.zeros(3), np.array([1.0, -2.0, 0.5]), t0=1.0, duration=2.0)
    assert np.abs(path.at(0.5)).max() == 0.0  # at rest at its start before it begins
    end = path.at(3.0)
    assert end[0] == pytest.approx([1.0, -2.0, 0.5]) and np.abs(end[1:]).max() < 1e-12
    assert path.at(2.0)[1] == pytest.approx(1.875 * np.array([1.0, -2.0, 0.5]) / 2.0)  # 15/8 of the mean speed
    h = 1e-6
    for t in (1.3, 2.0, 2.7):  # velocity and acceleration are the position's derivatives
        assert (path.at(t + h)[0] - path.at(t - h)[0]) / (2 * h) == pytest.approx(path.at(t)[1], abs=1e-6)
        assert (path.at(t + h)[1] - path.at(t - h)[1]) / (2 * h) == pytest.approx(path.at(t)[2], abs=1e-5)


def test_takeoff_go_to_and_land_take_the_durations_asked(world):
    world.takeoff("cf", 0.6, duration=2.0)
    fly(world, 3.0)
    (_, _), (took_off, _), (flying, _) = world.phases("cf")
    assert 1.7 < flying - took_off < 2.2  # flying once within 2 cm of its height, and settled: near the end
    start = world.time
    world.go_to("cf", (1.0, 0.0, 0.0), 1.5, yaw=0.5, relative=True)
    track = fly(world, 2.5)
    halfway = track[np.searchsorted(track[:, 0], start + 0.75), 1]
    assert halfway == pytest.approx(0.5, abs=0.05)  # along the path (a step would be at 0.9 m by now)
    arrived = track[np.flatnonzero(np.abs(track[:, 1] - 1.0) > 0.02)[-1], 0] - start
    assert arrived < 1.6 and track[:, 1].max() < 1.02  # overshoot 1.6 cm: the attitude lags as it brakes
    assert world.state("cf").yaw == pytest.approx(0.5, abs=0.01) and world.state("cf").z == pytest.approx(0.6, abs=0.01)
    world.land("cf", duration=1.5)
    fly(world, 2.5)
    (landing, _), (landed, phase) = world.phases("cf")[-2:]
    assert phase == LANDED and 1.2 < landed - landing < 1.8


def test_the_controller_holds_a_level_hover_with_the_weight_shared():
    state = BodyState(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.eye(3), np.zeros(3))
    thrusts = motor_thrusts(CRAZYFLIE, Gains(), state, Setpoint(np.array([0.0, 0.0, 1.0])))
    assert thrusts == pytest.approx(np.full(4, CRAZYFLIE.mass * GRAVITY / 4))


def test_a_flyer_above_another_is_named_before_the_team_lands():
    positions = np.array([[0.0, 0.0, 0.9], [1.0, 0.0, 1.0], [0.05, 0.02, 1.7], [1.13, 0.0, 0.5],
                          [3.0, 0.0, 0.0125], [3.05, 0.0, 0.0125], [5.0, 0.0, 1.0], [5.05, 0.0, 1.01]])  # fmt: skip
    # 1 and 3: 0.13 m aside; 4 and 5 both down, 6 and 7 side by side: they land apart
    assert stacked(positions, 0.12, 0.025) == [(2, 0, pytest.approx(np.hypot(0.05, 0.02)))]


def test_a_point_flyer_follows_its_setpoint_as_a_double_integrator_and_lands():
    """The kinematic world: the flyer is where its setpoint is; a setpoint with an
    acceleration moves it by ``v t + a t^2 / 2`` exactly; two that overlap crash."""
    w = PointFlyerWorld(0.05, MODEL)
    w.add_robot("cf", 0.0, 0.0, 0.0)
    w.add_robot("other", 1.0, 0.0, 0.0)
    w.takeoff("cf", 1.0)
    for _ in range(100):
        w.step()
    assert w.phase("cf") == FLYING and w.state("cf").z == 1.0 and w.phase("other") == LANDED
    w.set_command("cf", 0.0, 0.0, 1.0, 0.2, 0.0, 0.0, 0.1, 0.0, 0.0)
    for _ in range(20):  # 1 s
        w.step()
    assert w.state("cf").x == pytest.approx(0.2 + 0.1 / 2, abs=1e-12)
    assert w.state("cf").v == pytest.approx(0.2 + 0.1, abs=1e-12)
    w.land("cf")
    for _ in range(60):
        w.step()
    assert [p for _, p in w.phases("cf")] == ["landed", "taking off", "flying", "landing", "landed"]
    assert w.state("cf").z == pytest.approx(CRAZYFLIE.height / 2)
    w.takeoff("cf", 0.5)
    w.takeoff("other", 0.5)
    for _ in range(60):
        w.step()
    w.go_to("cf", (1.0, 0.0, 0.5), 1.0)  # into the other one
    for _ in range(40):
        w.step()
    assert w.phase("cf") == w.phase("other") == "crashed" and w.state("cf").z == pytest.approx(CRAZYFLIE.height / 2)
    low = PointFlyerWorld(0.05, MODEL)
    low.add_robot("cf", 0.0, 0.0, 0.0)
    low.takeoff("cf", 0.5)
    for _ in range(60):
        low.step()
    low.go_to("cf", (0.0, 0.0, -0.2), 1.0)  # flown into the floor, as in the rigid world
    for _ in range(40):
        low.step()
    assert low.phase("cf") == "crashed" and low.state("cf").vz == 0.0


def test_a_landing_to_a_height_not_below_the_flyer_lands_it_on_the_floor(world):
    world.takeoff("cf", 0.5)
    fly(world, 3.0)
    world.land("cf", height=0.8)  # above it: Crazyswarm2's planner would climb, then stop the motors in the air
    fly(world, 3.0)
    assert world.phase("cf") == LANDED and world.state("cf").z == pytest.approx(CRAZYFLIE.height / 2, abs=2e-3)

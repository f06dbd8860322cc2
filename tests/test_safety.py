"""The safety filters' math (choirbot.core.safety), against a maintained QP solver.

quadprog (a dense Goldfarb-Idnani solver) solves the same per-robot QPs, and the
central QP of Robotarium's barrier certificates over every robot at once; closed loops
are integrated in numpy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import quadprog

from choirbot.core.formation import team_velocities
from choirbot.core.integrators import unicycle_step
from choirbot.core.safety import (
    BRAKE,
    DEFAULT_GAIN,
    DeadlockRule,
    double_integrator_filter,
    keep_right,
    pair_halfplanes,
    project_onto_halfplanes,
    projection_point,
    single_integrator_filter,
    unicycle_filter,
    unicycle_keep_right,
)
from choirbot.core.scenario import load_scenario
from choirbot.core.unicycle import BURGER, create_si_to_uni_map
from choirbot.runner.laws import resolve_law

D, GAIN = 0.3, 100.0


def qp(u_nom: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """min |u - u_nom|^2 subject to A u <= b, by quadprog; None when infeasible."""
    n = len(u_nom)
    try:
        return quadprog.solve_qp(np.eye(n), np.asarray(u_nom, float), -A.T, -b, 0)[0]
    except ValueError:  # "constraints are inconsistent, no solution"
        return None


def central_si(u_nom: np.ndarray, x: np.ndarray, limit: float) -> np.ndarray:
    """Robotarium's central barrier certificate: one QP over every robot's input."""
    n = len(x)
    rows, b = [], []
    for i in range(n):
        for j in range(i + 1, n):
            diff = x[i] - x[j]
            row = np.zeros(2 * n)
            row[2 * i : 2 * i + 2], row[2 * j : 2 * j + 2] = -2 * diff, 2 * diff
            rows.append(row)
            b.append(GAIN * (diff @ diff - D**2) ** 3)
    A = np.vstack([np.array(rows), np.eye(2 * n), -np.eye(2 * n)])
    b = np.concatenate([b, np.full(4 * n, limit)])
    return qp(u_nom.ravel(), A, b).reshape(n, 2)


def spread(rng: np.random.Generator, n: int, size: float, spacing: float) -> np.ndarray:
    """n random points in a square of ``size``, at least ``spacing`` apart."""
    points: list[np.ndarray] = []
    while len(points) < n:
        p = rng.uniform(-size / 2, size / 2, 2)
        if all(np.linalg.norm(p - q) >= spacing for q in points):
            points.append(p)
    return np.array(points)


def pair_violations(x: np.ndarray, u: np.ndarray) -> float:
    """The largest excess of any pair's constraint -2 dx^T (u_i - u_j) <= gain h^3."""
    worst = -np.inf
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            diff = x[i] - x[j]
            worst = max(worst, -2 * diff @ (u[i] - u[j]) - GAIN * (diff @ diff - D**2) ** 3)
    return worst


@pytest.mark.parametrize(("dims", "most", "seed"), [(2, 7, 0), (3, 9, 1)])
def test_closed_form_solves_each_robots_qp_as_quadprog_does(dims, most, seed):
    """In the plane, and a flyer's in space: three unknowns, corners of three planes
    among the candidates."""
    rng = np.random.default_rng(seed)
    infeasible = 0
    for _ in range(300):
        k = rng.integers(1, most + 1)
        A, b, u_nom = rng.normal(size=(k, dims)), rng.normal(size=k), rng.normal(size=dims) * 2
        ours, theirs = project_onto_halfplanes(u_nom, A, b), qp(u_nom, A, b)
        if theirs is None:
            infeasible += 1
            assert ours is None
        else:
            np.testing.assert_allclose(ours, theirs, atol=1e-7)
    assert 0 < infeasible < 300  # both kinds were tried


def test_double_integrators_in_3d_meet_head_on_at_an_angle_and_stop_short():
    """Two flyers driven at each other, one from above: the 3-D filter keeps them D
    apart in space, within its acceleration limit; unfiltered, they would meet."""
    p = np.array([[-1.0, 0.0, 1.0], [1.0, 0.1, 1.6]])
    v = np.array([[0.4, 0.0, 0.1], [-0.4, 0.0, -0.2]])
    dt, closest = 0.01, np.inf
    for _ in range(int(10 / dt)):
        nominal = [-(p[i] - p[1 - i]) - v[i] for i in range(2)]
        a = np.array([double_integrator_filter(nominal[i], p[i], v[i], p[[1 - i]], v[[1 - i]], safety_distance=D,
                                               limit=1.0, dims=3).u for i in range(2)])  # fmt: skip
        assert np.abs(a).max() <= 1.0 + 1e-9
        p, v = p + dt * v + 0.5 * dt**2 * a, v + dt * a
        closest = min(closest, float(np.linalg.norm(p[0] - p[1])))
    assert D - 0.01 <= closest < D + 0.05
    assert keep_right(np.array([1.0, 0.0, 0.3])) == pytest.approx([0.0, -1.0, 0.3])  # a sidestep, its climb kept


def test_a_safe_nominal_input_passes_unchanged():
    u = np.array([0.1, -0.05])
    far = np.array([[5.0, 5.0], [-4.0, 2.0]])
    result = single_integrator_filter(u, np.zeros(2), far, safety_distance=D, limit=0.2)
    assert result.status == "nominal" and result.u is not None and np.array_equal(result.u, u)
    command = unicycle_filter(0.2, 1.0, np.array([0.0, 0.0, 0.3]), np.array([[5.0, 5.0, 0.0]]),
                              safety_distance=D, limits=BURGER)  # fmt: skip
    assert command.status == "nominal" and command.u.tolist() == [0.2, 1.0]


def test_per_robot_filters_together_are_as_safe_as_the_central_qp():
    """On random teams every pair's constraint holds for the robots' outputs taken
    together, as for the central QP; the split costs something (the central optimum
    changes the inputs least), and never more constraints than needed."""
    rng = np.random.default_rng(1)
    limit = 0.2
    for _ in range(40):
        n = rng.integers(3, 9)
        x = spread(rng, n, 2.0, D * 1.05)
        u_nom = rng.uniform(-limit, limit, (n, 2))
        ours = np.array(
            [single_integrator_filter(u_nom[i], x[i], np.delete(x, i, 0), safety_distance=D, limit=limit).u
             for i in range(n)]
        )  # fmt: skip
        central = central_si(u_nom, x, limit)
        assert pair_violations(x, ours) <= 1e-9
        assert pair_violations(x, central) <= 1e-9
        assert np.all(np.abs(ours) <= limit + 1e-12)
        assert np.sum((central - u_nom) ** 2) <= np.sum((ours - u_nom) ** 2) + 1e-12


def test_the_split_is_the_central_qp_for_a_pair_that_approaches_symmetrically():
    """Two robots whose nominal inputs close their gap equally: each robot's half is
    exactly what the central QP gives it."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        x = np.array([[0.0, 0.0], rng.uniform(-0.5, 0.5, 2)])
        x[1] *= (D * 1.1) / np.linalg.norm(x[1])
        approach, slide = rng.uniform(0.05, 0.2), rng.normal(size=2) * 0.05
        e = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
        slide -= (slide @ e) * e  # a common sideways part changes no distance
        u_nom = np.array([approach * e + slide, -approach * e + slide])
        ours = np.array([single_integrator_filter(u_nom[i], x[i], x[[1 - i]], safety_distance=D).u for i in range(2)])
        np.testing.assert_allclose(ours, central_si(u_nom, x, 10.0), atol=1e-8)
        assert not np.allclose(ours, u_nom)  # the constraint was active


def test_no_safe_input_brakes_instead_of_raising():
    boxed = np.array([[0.25, 0.0], [-0.25, 0.0], [0.0, 0.25], [0.0, -0.25]])  # closer than D all round
    result = single_integrator_filter(np.array([0.1, 0.0]), np.zeros(2), boxed, safety_distance=D, limit=0.2)
    assert result.status == BRAKE and result.u.tolist() == [0.0, 0.0]
    ahead = np.array([[0.31, 0.0]])  # 1 m/s towards it, 0.1 m/s^2 at most: too late
    di = double_integrator_filter(np.zeros(2), np.zeros(2), np.array([1.0, 0.0]), ahead, np.zeros((1, 2)),
                                  safety_distance=D, limit=0.1)  # fmt: skip
    assert di.status == BRAKE and di.u.tolist() == [-0.1, 0.0]  # braking against its velocity


def test_unicycle_filter_keeps_projection_points_apart_within_the_limits():
    rng = np.random.default_rng(3)
    for _ in range(40):
        n = rng.integers(2, 7)
        poses = np.column_stack([spread(rng, n, 1.5, D + 0.12), rng.uniform(-np.pi, np.pi, n)])
        nominal = np.column_stack([rng.uniform(-0.22, 0.22, n), rng.uniform(-2.84, 2.84, n)])
        out = np.array(
            [unicycle_filter(*nominal[i], poses[i], np.delete(poses, i, 0), safety_distance=D, limits=BURGER).u
             for i in range(n)]
        )  # fmt: skip
        assert np.all(np.abs(out[:, 0]) <= BURGER.max_linear + 1e-12)
        assert np.all(np.abs(out[:, 1]) <= BURGER.max_angular + 1e-12)
        p = projection_point(poses)
        heading = np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
        normal = np.column_stack([-heading[:, 1], heading[:, 0]])
        p_dot = out[:, :1] * heading + 0.05 * out[:, 1:] * normal
        for i in range(n):
            A, b = pair_halfplanes(p[i], np.delete(p, i, 0), D + 0.1, GAIN)
            assert np.all(A @ p_dot[i] <= b + 1e-9)  # each robot's half: the pairs are safe


def swap_positions(n: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    angles = 2 * np.pi * np.arange(n) / n
    start = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    return start, -start


@pytest.mark.slow
def test_single_integrators_swapping_deadlock_without_the_rule_and_pass_with_it():
    start, goal = swap_positions(8, 3.0)
    dt, speed = 0.05, 0.22
    for rule in (False, True):
        x, rules, closest = start.copy(), [DeadlockRule() for _ in range(8)], np.inf
        for _ in range(int(60 / dt)):
            u = np.zeros_like(x)
            for i in range(8):
                nominal = goal[i] - x[i]
                nominal *= min(1.0, speed / np.linalg.norm(nominal))
                others = np.delete(x, i, 0)
                result = single_integrator_filter(nominal, x[i], others, safety_distance=D, limit=speed)
                let_through = float(np.linalg.norm(result.u))
                if rule and rules[i].update(dt, float(np.linalg.norm(nominal)), let_through, result.changed):
                    result = single_integrator_filter(keep_right(nominal), x[i], others, safety_distance=D, limit=speed)
                u[i] = result.u
            x = x + dt * u
            gaps = np.linalg.norm(x[:, None] - x[None], axis=2) + 10 * np.eye(8)
            closest = min(closest, gaps.min())
        error = np.linalg.norm(x - goal, axis=1).max()
        assert closest >= D - 0.01
        if rule:
            assert error < 0.1 and all(r.episodes >= 1 for r in rules)
        else:
            assert error > 3.0  # stuck in a ring around the centre


@pytest.mark.slow
def test_unicycles_swapping_with_the_rule_reach_their_goals_apart():
    start, goal = swap_positions(8, 3.0)
    poses = np.column_stack([start, np.arctan2(-start[:, 1], -start[:, 0])])
    si_to_uni = create_si_to_uni_map(linear_gain=1.0, angular_gain=3.0)
    dt, rules, closest = 0.05, [DeadlockRule() for _ in range(8)], np.inf
    for _ in range(int(90 / dt)):
        commands = np.zeros((8, 2))
        for i in range(8):
            nominal_v = goal[i] - poses[i, :2]
            nominal_v *= min(1.0, 0.22 / np.linalg.norm(nominal_v))
            v, w = si_to_uni(nominal_v, poses[i, 2:3])[0]
            others = np.delete(poses, i, 0)
            result = unicycle_filter(v, w, poses[i], others, safety_distance=D, limits=BURGER)
            speeds = np.hypot([v, result.u[0]], [0.05 * w, 0.05 * result.u[1]])  # the projection point's
            if rules[i].update(dt, speeds[0], speeds[1], result.changed):
                v, w = unicycle_keep_right(v, w, poses[i, 2])
                result = unicycle_filter(v, w, poses[i], others, safety_distance=D, limits=BURGER)
            commands[i] = result.u
        poses = unicycle_step(poses, commands, dt)
        gaps = np.linalg.norm(poses[:, None, :2] - poses[None, :, :2], axis=2) + 10 * np.eye(8)
        closest = min(closest, gaps.min())
    assert closest >= D - 0.01
    assert np.linalg.norm(poses[:, :2] - goal, axis=1).max() < 0.1


def test_double_integrators_head_on_stop_short_of_each_other():
    p = np.array([[-1.0, 0.0], [1.0, 0.0]])
    v = np.array([[0.5, 0.0], [-0.5, 0.0]])
    dt, closest = 0.01, np.inf
    for _ in range(int(10 / dt)):
        a = np.array(
            [
                double_integrator_filter(
                    -(p[i] - p[1 - i]) - v[i], p[i], v[i], p[[1 - i]], v[[1 - i]], safety_distance=D, limit=1.0
                ).u
                for i in range(2)
            ]
        )  # fmt: skip  (nominal: each drives at the other)
        p, v = p + dt * v + 0.5 * dt**2 * a, v + dt * a
        closest = min(closest, float(np.linalg.norm(p[0] - p[1])))
    assert D - 0.01 <= closest < D + 0.05


def test_keep_right_turns_clockwise_and_the_rule_engages_then_releases():
    np.testing.assert_allclose(keep_right(np.array([1.0, 0.0])), [0.0, -1.0], atol=1e-15)
    rule, blocked = (
        DeadlockRule(detect_s=0.5),
        single_integrator_filter(np.array([0.2, 0.0]), np.zeros(2), np.array([[D, 0.0]]), safety_distance=D),
    )
    assert blocked.changed and np.linalg.norm(blocked.u) < 0.01
    speed = float(np.linalg.norm(blocked.u))
    assert not any(rule.update(0.1, 0.2, speed, True) for _ in range(4))
    assert rule.update(0.1, 0.2, speed, True) and rule.episodes == 1
    assert not rule.update(0.1, 0.2, 0.2, False) and rule.episodes == 1  # the way is free: released


@pytest.mark.parametrize("u", [np.array([np.nan, 0.0]), np.array([0.0, np.inf])])
def test_a_nonfinite_nominal_input_brakes(u):
    assert single_integrator_filter(u, np.zeros(2), np.zeros((0, 2)), safety_distance=D).status == BRAKE


SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"


def test_the_swap_scenario_is_a_circle_of_antipodal_goals():
    scenario = load_scenario(SCENARIOS / "swap.yaml")
    start = scenario.initial_positions[:, :2]
    np.testing.assert_allclose(np.linalg.norm(start, axis=1), 3.0, atol=1e-12)
    np.testing.assert_allclose(scenario.target[:, :2], -start, atol=1e-12)
    headings = np.column_stack([np.cos(scenario.initial_yaws), np.sin(scenario.initial_yaws)])
    np.testing.assert_allclose(headings, -start / 3.0, atol=1e-12)  # each faces the centre
    assert scenario.safety.distance_m == 0.3 and not scenario.adjacency.any()


def test_the_tight_grid_converges_filtered_in_a_numpy_model_of_its_loop():
    """grid24_tight.yaml's loop in numpy (the formation law, ChoiRbot's unicycle map,
    each robot's filter on the robots within its sensing radius, exact unicycles at its
    rate): it converges, nobody closer than the safety distance (less 1 cm)."""
    scenario = load_scenario(SCENARIOS / "grid24_tight.yaml")
    law = resolve_law(scenario)
    weights, gain = scenario.parameter("weights"), scenario.guidance.parameters["gain"]
    safety, n, dt = scenario.safety, scenario.n, 1.0 / scenario.rate_hz
    si_to_uni = create_si_to_uni_map()
    poses = np.column_stack([scenario.initial_positions[:, :2], scenario.initial_yaws])
    rules, closest = [DeadlockRule() for _ in range(n)], np.inf
    for _ in range(int(40 / dt)):
        commands = si_to_uni(team_velocities(poses[:, :2], weights, gain), poses[:, 2])
        for i in range(n):
            gaps = np.linalg.norm(poses[:, :2] - poses[i, :2], axis=1)
            others = poses[(gaps <= safety.sensing_radius_m) & (gaps > 0)]
            kept = dict(safety_distance=safety.distance_m, limits=BURGER, gain=safety.gain or DEFAULT_GAIN)
            result = unicycle_filter(*commands[i], poses[i], others, **kept)
            v, w = commands[i]
            speeds = np.hypot([v, result.u[0]], [0.05 * w, 0.05 * result.u[1]])
            if rules[i].update(dt, speeds[0], speeds[1], result.changed):
                result = unicycle_filter(*unicycle_keep_right(v, w, poses[i, 2]), poses[i], others, **kept)
            commands[i] = result.u
        poses = unicycle_step(poses, commands, dt)
        gaps = np.linalg.norm(poses[:, None, :2] - poses[None, :, :2], axis=2) + 10 * np.eye(n)
        closest = min(closest, gaps.min())
        if law.convergence.metric(poses[:, :2], scenario) < scenario.tolerance_m:
            break
    assert law.convergence.metric(poses[:, :2], scenario) < scenario.tolerance_m
    assert closest >= safety.distance_m - 0.01


def test_contacts_count_only_up_to_the_run_s_end():
    """The simulator steps on after the run's end while the runner catches up: what it
    counts then is not the run's, so two runs of the same samples report the same."""
    from choirbot.core.metrics import contacts_until

    runs = {"agent_0-agent_1": [[3, 5], [9, 12]], "agent_1-agent_2": [[4, 4], [20, 30]]}
    tick_ns = 10_000_000
    assert contacts_until(runs, tick_ns, 100_000_000) == {"steps": 5, "pair_steps": 6, "pairs": 2}  # ticks 3-5, 9-10
    assert contacts_until(runs, tick_ns, 40_000_000) == {"steps": 2, "pair_steps": 3, "pairs": 2}
    assert contacts_until(runs, tick_ns, 20_000_000) == {"steps": 0, "pair_steps": 0, "pairs": 0}
    assert contacts_until(runs, tick_ns, 10**12) == {"steps": 18, "pair_steps": 19, "pairs": 2}


def test_a_law_that_asks_more_than_the_speed_limit_is_slowed_not_deadlocked():
    """Alone, a single integrator asked for 10 m/s gets its 1 m/s: the filter changed the
    command (the limit), but let through all the robot could do, so the deadlock rule
    stays off; judged against the raw 10 m/s, it would turn the robot right."""
    from choirbot.core.robots import SINGLE_INTEGRATOR
    from choirbot.core.safety import DeadlockRule
    from choirbot.core.safety_maps import IntegratorSafety

    safety = IntegratorSafety(SINGLE_INTEGRATOR, 1, distance=0.3, gain=0.0, limit=0.0, projection=0.05)
    nominal, nobody = np.array([10.0, 0.0]), (np.zeros((0, 4)), np.zeros((0, 2)))
    result = safety.solve(nominal, np.zeros(3), 0.0, None, *nobody)
    assert result.changed and np.allclose(result.u, [1.0, 0.0])
    reachable, raw = DeadlockRule(), DeadlockRule()
    for _ in range(100):  # 1 s at 100 Hz, twice the rule's detect_s
        reachable.update(0.01, safety.reachable_speed(nominal), safety.speed(result.u), result.changed)
        raw.update(0.01, safety.speed(nominal), safety.speed(result.u), result.changed)
    assert (reachable.episodes, raw.episodes) == (0, 1)

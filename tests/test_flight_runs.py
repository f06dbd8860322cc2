"""A flying team end to end: six Crazyflies take off from the floor, form a regular
octahedron with the flagship's distance law in 3-D, and land, over real DDS with the
rigid-body world (docs/quadrotors.md); judged by the target's edge lengths in 3-D and
by each flyer's phases; the run repeats to the last bit. A flying scenario it cannot
fly is named before anything starts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.formation import edge_errors
from choirbot.core.pace import wall_at
from choirbot.core.scenario import scenario_from_dict
from choirbot.errors import ChoirbotError
from choirbot.guidance.distributed_control import usable_input
from choirbot.ros.figures import read_figures
from choirbot.runner import run
from choirbot.runner.options import RunOptions
from choirbot.runner.parameters import remappings
from choirbot.runner.plan import make_plan
from choirbot.runner.results import FIGURES
from sim_bridge.figures import PACE

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"
DOC = yaml.safe_load((SCENARIOS / "octahedron.yaml").read_text())


@pytest.mark.slow
def test_six_crazyflies_take_off_form_an_octahedron_and_land(tmp_path):
    """(Rigid flying runs repeat to the bit: the bearing formation's test shows it.)"""
    first = run(SCENARIOS / "octahedron.yaml", out=tmp_path / "a", plots=False)
    assert first.converged
    final = np.array(first.metrics["final_positions_m"])
    assert final.shape == (6, 3) and final[:, 2].min() > 0.5  # in the air, in 3-D
    target = np.array(DOC["target"]["positions"])
    lengths = np.linalg.norm(target[:, None] - target[None], axis=2) * (1 - np.eye(6))
    assert np.abs(edge_errors(final, lengths)).max() < 0.05  # every edge of the octahedron, in 3-D
    flight = first.metrics["flight"]
    assert flight["crashed"] == []
    for name, phases in flight["phases"].items():
        assert [p for _, p in phases] == ["landed", "taking off", "flying", "landing", "landed"], name


def test_the_octahedron_flies_as_points_in_the_kinematic_world_and_repeats(tmp_path):
    """``--mode kinematic``: the flyers follow their setpoints exactly, one step per
    clock tick; the same law, the same phases, the same edge lengths reached."""
    first = run(SCENARIOS / "octahedron.yaml", out=tmp_path / "a", plots=False, mode="kinematic")
    assert first.converged and first.metrics["final_max_edge_error_m"] < 0.05
    assert first.metrics["flight"]["crashed"] == [] and first.metrics["flight"]["clamped_motor_steps"] == 0
    for name, phases in first.metrics["flight"]["phases"].items():
        assert [p for _, p in phases] == ["landed", "taking off", "flying", "landing", "landed"], name
    again = run(SCENARIOS / "octahedron.yaml", out=tmp_path / "b", plots=False, mode="kinematic")
    assert (first.folder / "trajectories.csv").read_bytes() == (again.folder / "trajectories.csv").read_bytes()


@pytest.mark.slow
def test_six_flyers_swap_through_the_centre_kept_apart_in_3d_by_their_safety_filters(tmp_path):
    """``crazyflie_swap.yaml``: every path crosses at the centre, at 1 m. Filtered (in
    3-D, between each law and its controller), every pair stays 0.3 m apart and every
    flyer reaches its goal; unfiltered, they all crash. In the kinematic world, which
    flies the flyers as the filter's single integrators (the rigid world: 0.36 m)."""
    swap = SCENARIOS / "crazyflie_swap.yaml"
    result = run(swap, out=tmp_path / "on", plots=False, mode="kinematic")
    assert result.succeeded, result.end_reason
    m = result.metrics
    assert m["min_pairwise_distance_m"] >= 0.3 - 0.01 and m["flight"]["crashed"] == []
    assert m["safety"]["filter"]["deadlocks"] >= 1 and m["safety"]["filter"]["braked"] == 0
    off = run(swap, out=tmp_path / "off", plots=False, mode="kinematic", safety="off", duration=12.0)
    assert sorted(off.metrics["flight"]["crashed"]) == [f"cf{i}" for i in range(6)]


@pytest.mark.slow
def test_the_bearing_formations_double_integrators_filtered_in_3d_converge_as_unfiltered(tmp_path):
    """The filter on each follower's 3-D acceleration (a double integrator's barrier),
    before its controller: every step filtered, the formation as without it."""
    result = run(SCENARIOS / "quadrotor_bearing.yaml", out=tmp_path, plots=False, safety="on", mode="kinematic")
    assert result.succeeded and result.metrics["final_max_bearing_error_m"] < 0.05
    filters = result.metrics["safety"]["filter"]["agents"]
    assert all(f["commands"] >= result.metrics["sim_time_s"] * 50 for f in filters.values())


@pytest.mark.slow
def test_a_rehearsal_flies_as_on_crazyswarm2_and_a_killed_agents_flyer_is_landed_by_its_watchdog(tmp_path):
    """Real time, agents on timers in processes of their own, poses from motion capture,
    and a watchdog per flyer: agent 2's lands its flyer through Crazyswarm2's services
    once agent 2 is killed. (The simulator's own watchdog, which lands a flyer in a
    lockstep run, is off here: tests/test_crazyswarm.py has it.)"""
    result = run(SCENARIOS / "octahedron.yaml", out=tmp_path, plots=False, rehearsal=True, kill_agent=2, at=8.0,
                 duration=12.5)  # fmt: skip
    m = result.metrics
    assert m["rehearsal"]["judged_from"] == "/vrpn_mocap/<ns>/pose" and m["layout"] == "per-agent"
    watchdogs = m["rehearsal"]["watchdogs"]
    assert watchdogs.pop("agent_2")["stops"] == 1 and all("stops" not in w for w in watchdogs.values())
    assert all(w["forwarded"] > 150 and "after_landing" not in w for w in watchdogs.values())  # 20 Hz, 12 s
    phases = m["flight"]["phases"]
    (landing_at, _), (landed_at, phase) = phases["cf2"][-2:]
    # Its watchdog lands it 1 s of wall time after its last setpoint (the kill is at the
    # first step the runner sees from 8 s on), checked every 0.2 s: judged in wall time,
    # the watchdog's frame, through the simulator's pace (on a machine that cannot keep
    # real time, a wall second is less than a sim second: m["real_time"] says so).
    pace = read_figures(result.folder / FIGURES)[PACE]["segments"]
    assert phase == "landed" and 0.8 < wall_at(pace, landing_at) - wall_at(pace, m["fault"]["at_s"]) < 1.8
    assert 1.8 < landed_at - landing_at < 3.0  # the landing, in sim time: 2.5 s to 4 cm, motors off
    others = [phases[f"cf{i}"] for i in (0, 1, 3, 4, 5)]
    assert all(p[-3][1] == "flying" and p[-2][0] >= 12.5 for p in others)  # they flew on until the run's end
    assert m["flight"]["crashed"] == [] and m["fault"]["killed_robot_at_rest_after_s"] < 5.0


@pytest.mark.slow
@pytest.mark.parametrize("layout", ["single", "per-agent", "per-node"])
def test_choirbots_quadrotor_bearing_formation_takes_off_converges_in_3d_and_lands(tmp_path, layout):
    result = run(SCENARIOS / "quadrotor_bearing.yaml", out=tmp_path / "a", plots=False, layout=layout)
    assert result.converged and result.metrics["final_max_bearing_error_m"] < 0.05
    final = np.array(result.metrics["final_positions_m"])
    np.testing.assert_allclose(final[:2, :2], [[1.0, 0.0], [2.0, 0.0]], atol=1e-6)  # the leaders held
    # the square's bearings: the followers above (2, 1) and (1, 1), at the leaders' height, in 3-D
    np.testing.assert_allclose(final[2:], [[2.0, 1.0, final[0, 2]], [1.0, 1.0, final[0, 2]]], atol=0.05)
    assert abs(final[0, 2] - 1.0) < 0.02  # at the takeoff height
    flight = result.metrics["flight"]
    assert flight["crashed"] == [] and all(p[-1][1] == "landed" for p in flight["phases"].values())
    if layout == "single":
        again = run(SCENARIOS / "quadrotor_bearing.yaml", out=tmp_path / "b", plots=False)
        assert (result.folder / "trajectories.csv").read_bytes() == (again.folder / "trajectories.csv").read_bytes()


def scenario(**fields) -> dict:
    return {**DOC, **fields}


@pytest.mark.parametrize(
    ("doc", "named"),
    [
        (scenario(takeoff_height_m=-1.0), "takeoff_height_m must be a positive height (m)"),
        (scenario(takeoff_height_m=[1.0, 1.2]), "or one per flyer (N = 6)"),
        (scenario(pose_source="ground_truth"), "pose_source ground_truth: not yet for a flying team"),
        (scenario(robot_names=["cf1", "cf2", "cf3", "cf4", "cf5", "cf1"]), "robot_names must name each of the N = 6"),
        (scenario(robot_names=["cf1", "cf2"]), "robot_names must name each of the N = 6 flyers once"),
        (scenario(robot_names=["cf 1", "cf2", "cf3", "cf4", "cf5", "cf6"]), "each a ROS name"),
        (scenario(robot_names=["cf1", "all", "cf3", "agent_0", "cf5", "cf6"]),
         "robot_names: ['all', 'agent_0'] are taken"),
        (scenario(initial={"positions": [[0.8, 0.0, 0.5], *([[float(k), 2.0, 0.0] for k in range(5)])]}),
         "flyers start on the floor, so their z must be 0"),
        (scenario(initial={"positions": [[0.0, 0.0], [0.05, 0.0], [1, 1], [2, 2], [3, 3], [4, 4]]}),
         "initial.positions of agent_0 and agent_1 are 0.050 m apart: robots would overlap"),
        ({**scenario(robot="single_integrator"), "guidance": DOC["guidance"]},
         "takeoff_height_m is for robots that fly; a single_integrator does not"),
        ({k: v for k, v in scenario(robot="single_integrator").items() if k != "takeoff_height_m"},
         "target.positions: a single_integrator moves in the plane, so their z must be 0"),
        ({k: v for k, v in scenario(robot="single_integrator", robot_names=list("abcdef")).items()
          if k != "takeoff_height_m"}, "robot_names is for flyers, named by their server"),
    ],
)  # fmt: skip
def test_a_flying_scenario_it_cannot_fly_is_named(doc, named):
    with pytest.raises(ChoirbotError) as error:
        make_plan(scenario_from_dict(doc), RunOptions())
    assert named in str(error.value)


def test_a_flying_team_s_rehearsal_names_its_robots_as_crazyswarm2_does():
    plan = make_plan(scenario_from_dict({**DOC, "robot_names": [f"cf{k}" for k in range(230, 236)]}),
                     RunOptions(rehearsal=True))  # fmt: skip
    params = plan.node_parameters()
    assert params["/agent_1/guidance"]["mocap_topic"] == "/vrpn_mocap/cf231/pose"
    assert params["/simulator"]["spawn_namespaces"][1] == "cf231" and params["/simulator"]["cmd_vel_timeout_sec"] == 0
    assert remappings(plan.scenario, plan.law, 1) == {
        "controller": ["cmd_full_state:=cmd_full_state_agent"],
        "watchdog": ["cmd_full_state:=/cf231/cmd_full_state", "notify_setpoints_stop:=/cf231/notify_setpoints_stop",
                     "land:=/cf231/land"]}  # fmt: skip


def test_a_law_that_gives_a_flyer_2_numbers_is_named():
    assert (
        usable_input([0.1, 0.2], dims=3)
        == "returned [0.1, 0.2], 2 numbers for a robot that flies: its input is 3 (x, y, z)"
    )
    assert usable_input([0.1, 0.2]).tolist() == [0.1, 0.2, 0.0]

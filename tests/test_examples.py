"""Every bundled example, end to end through the runner (called as a library): it
converges by its own metric, recomputed here from the robots' odometry; a second run
repeats the first one's samples to the last bit; and a third, in the per-agent layout
and recorded to MCAP, records every robot's odometry as the runner saw it."""

from pathlib import Path

import numpy as np
import pytest

from choirbot.core.recording import STATE_COLUMNS
from choirbot.core.scenario import load_scenario
from choirbot.ros.bag import odometry_samples
from choirbot.runner import run
from choirbot.runner.laws import resolve_law

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "choirbot_examples" / "scenarios"
#: Sim seconds of the repeated and the recorded runs: long enough for every robot to move.
REPEAT_SEC = 2.0


def samples(out: Path) -> tuple[np.ndarray, np.ndarray]:
    """A results folder's trajectories.csv: times (T,) and states (T, N, 7), every digit."""
    rows = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1)
    return rows[:, 0], rows[:, 1:].reshape(len(rows), -1, len(STATE_COLUMNS))


def check_containment(metrics: dict, final: np.ndarray, scenario) -> None:
    assert max(metrics["final_hull_distances_m"]) <= 0.05
    assert metrics["initial_max_hull_distance_m"] > 1.0
    np.testing.assert_array_equal(final[scenario.leaders], scenario.initial_positions[scenario.leaders, :2])


def check_bearing(metrics: dict, final: np.ndarray, scenario) -> None:
    np.testing.assert_allclose(final, [[1, 0], [2, 0], [2, 1], [1, 1]], atol=0.05)  # half the target square
    np.testing.assert_array_equal(final[scenario.leaders], scenario.initial_positions[scenario.leaders, :2])


def check_leader_follower(metrics: dict, final: np.ndarray, scenario) -> None:
    assert np.linalg.norm(final[0] - [2.0, -1.6]) <= 0.05  # the leader at its last waypoint
    assert metrics["min_pairwise_distance_m"] > 2 * scenario.model.footprint_radius  # nobody touched


EXAMPLES = {
    "containment": (check_containment, 6),
    "bearing_formation": (check_bearing, 4),
    "leader_follower": (check_leader_follower, 4),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example_converges_repeats_to_the_bit_and_records(tmp_path, name):
    check, n = EXAMPLES[name]
    scenario_file = SCENARIOS / f"{name}.yaml"
    scenario = load_scenario(scenario_file)
    convergence = resolve_law(scenario).convergence

    result = run(scenario_file, out=tmp_path / "single")
    assert result.succeeded, result.end_reason
    metrics = result.metrics
    assert metrics["converged"] and metrics["layout"] == "single" and metrics["processes"] == 2
    times, states = samples(tmp_path / "single")
    final = states[-1, :, :2]
    np.testing.assert_array_equal(final, metrics["final_positions_m"])
    assert convergence.metric(final, scenario) == metrics[f"final_{convergence.key}"] <= 0.05
    assert convergence.metric(states[0, :, :2], scenario) > 0.3  # there was something to do
    check(metrics, final, scenario)
    for plot in ("plot.png", "trajectories.png", convergence.plot_file, "min_distance.png", "commands.png"):
        assert (tmp_path / "single" / plot).read_bytes()[:4] == b"\x89PNG", plot
    assert (tmp_path / "single" / "animation.mp4").read_bytes()[4:8] == b"ftyp"  # every run's video

    result = run(scenario_file, out=tmp_path / "again", duration=REPEAT_SEC, plots=False)
    assert not result.succeeded and result.complete, result.end_reason  # stopped before converging, as asked
    again = result.metrics
    assert again["end_reason"] == f"not converged within --duration {REPEAT_SEC:g} s of sim time"
    assert again["performance"]["late_steps"] == {}, again["performance"]  # else another run
    assert times[0] == 0 and again["samples"] > 1  # both recorded from the first step (no sample lost)
    # the same step of the first run (sim_time_s is rounded to the stamps' nanoseconds)
    k = int(np.flatnonzero(np.round(times, 9) == again["sim_time_s"])[0])
    assert k > 0
    np.testing.assert_array_equal(again["final_positions_m"], states[k, :, :2])  # bit for bit

    # Across processes too, unless the load outruns lockstep's wall-clock bounds
    # (docs/speed.md): so here the recording is checked against its own run.
    bag = tmp_path / "per-agent" / "run.mcap"
    result = run(scenario_file, out=tmp_path / "per-agent", layout="per-agent", record=bag, duration=REPEAT_SEC,
                 plots=False)  # fmt: skip
    assert not result.succeeded and result.complete, result.end_reason
    recorded_run = result.metrics
    assert recorded_run["processes"] == n + 2  # this one, the simulator, one per agent
    assert recorded_run["recording"]["lost"] == 0, recorded_run["recording"]
    bag_times, bag_states = odometry_samples(bag, scenario.namespaces, scenario.rate_hz,
                                             holonomic=scenario.model.holonomic)  # fmt: skip
    recorded = bag_states[int(np.flatnonzero(np.isclose(bag_times, recorded_run["sim_time_s"]))[0]), :, :2]
    np.testing.assert_array_equal(recorded, recorded_run["final_positions_m"])  # what the robots said, recorded
    assert convergence.metric(recorded, scenario) == recorded_run[f"final_{convergence.key}"]

"""The distributed MPC end to end (docs/optimisation.md): ChoiRbot's example and its
planar variant run on robots over real DDS, judged at their samples from the robots'
odometry against the centralised MPC the run computes (one QP over every agent, the
same solver) and against the core's distributed closed loop; the same in every layout,
to the last bit in one; a neighbour killed is named and the others hold; a scenario it
cannot run is named before anything starts, exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.naming import agent_namespace
from choirbot.core.scenario import scenario_from_dict
from choirbot.errors import ChoirbotError
from choirbot.runner import run
from choirbot.runner.options import RunOptions
from choirbot.runner.plan import make_plan

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"
DOC = yaml.safe_load((SCENARIOS / "mpc.yaml").read_text())


def judged(metrics: dict) -> dict:
    """What every run of the MPC must show: each constraint at each sample, the states
    at the origin, the cost the centralised MPC's, the robots on the core's loop."""
    mpc = metrics["mpc"]
    assert min(mpc["worst_margin"].values()) >= -1e-9, mpc["worst_margin"]
    assert mpc["final_state_max_m"] < 0.05 and metrics["final_max_goal_distance_m"] < 0.05
    assert abs(mpc["cost_gap"]) < 0.05
    assert mpc["distance_from_the_cores_loop_m"] < 1e-6  # integrators: the model is exact
    figures = metrics["law_figures"]
    assert sorted(figures) == [agent_namespace(i) for i in range(4)]
    assert all(f["qps"] >= mpc["samples"] - 1 and f["qp_ms_mean"] > 0 for f in figures.values())
    return mpc


@pytest.mark.slow
@pytest.mark.parametrize("layout", ["single", "per-agent", "per-node"])
def test_choirbots_example_keeps_every_constraint_and_costs_the_centralised_mpcs(tmp_path, layout):
    result = run(SCENARIOS / "mpc.yaml", out=tmp_path / "a", plots=layout == "single", layout=layout)
    assert result.converged
    judged(result.metrics)
    if layout == "single":
        again = run(SCENARIOS / "mpc.yaml", out=tmp_path / "b", plots=False)
        assert (result.folder / "trajectories.csv").read_bytes() == (again.folder / "trajectories.csv").read_bytes()
        assert (result.folder / "mpc.png").stat().st_size > 0


@pytest.mark.slow
def test_the_planar_variant_keeps_its_robots_apart_by_the_coupling(tmp_path):
    result = run(SCENARIOS / "mpc_planar.yaml", out=tmp_path, plots=False)
    assert result.converged
    mpc = judged(result.metrics)
    assert mpc["worst_margin"]["coupling_m"] < 0.1  # it nearly binds at the start
    assert result.metrics["min_pairwise_distance_m"] > 0.5  # goals 2 m apart, states at most 1.5 m


@pytest.mark.slow
def test_a_neighbour_killed_is_named_and_the_others_hold(tmp_path):
    result = run(SCENARIOS / "mpc.yaml", out=tmp_path, plots=False, kill_agent=2, at=3.0, duration=6.0)
    failed = result.metrics["solves"][0]["failed"]
    assert sorted(failed) == ["agent_0", "agent_1", "agent_3"]
    assert all("no data from agent(s) [2]" in why for why in failed.values())
    assert result.metrics["fault"]["others"] == {}  # nobody kept going
    final = np.array(result.metrics["final_positions_m"])[:, 0]
    assert np.all(final > 3.5)  # where they were at 3 s: each held


PUSHED = """
from choirbot.guidance import MpcGuidance


class Pushed(MpcGuidance):
    \"\"\"Agent 1 finds itself 3 m further out from t = 5 s: no plan keeps the coupling.\"\"\"

    def _state_at_the_sample(self):
        x = super()._state_at_the_sample()
        return x + 3.0 if self.agent_id == 1 and self.round_number >= 50 else x
"""


def run_law(tmp_path: Path, source: str, cls: str, **options):
    """mpc.yaml with its guidance a subclass of MpcGuidance written in ``source``, in its
    own file beside the scenario."""
    (tmp_path / f"{cls.lower()}.py").write_text(source)
    doc = {**DOC, "guidance": {**DOC["guidance"], "class": f"{cls.lower()}.py:{cls}"}}
    (tmp_path / f"{cls.lower()}.yaml").write_text(yaml.safe_dump(doc))
    return run(tmp_path / f"{cls.lower()}.yaml", out=tmp_path / "run", plots=False, **options)


@pytest.mark.slow
def test_a_qp_with_no_solution_at_run_time_is_named_and_every_robot_holds(tmp_path):
    result = run_law(tmp_path, PUSHED, "Pushed", duration=6.0)
    assert not result.converged
    failed = result.metrics["solves"][0]["failed"]
    named = "agent 1's QP at t = 5.1 s: no plan from [5.5104] with |u| <= 0.5 keeps within 2 of agent 0's plan"
    assert named in failed["agent_1"]
    assert "agent(s) [1] sent no round of solve 1" in failed["agent_2"]
    assert sorted(failed) == [agent_namespace(i) for i in range(4)]
    at_5 = np.array(result.metrics["final_positions_m"])[:, 0]
    assert np.all(np.abs(at_5 - at_5.mean()) < 0.5) and np.all(at_5 > 2.0)  # they stopped where they were


BROKEN = """
import numpy as np

from choirbot.guidance import MpcGuidance


class Broken(MpcGuidance):
    \"\"\"Agent 3's input turns to NaN from t = 2 s.\"\"\"

    def command(self):
        u = super().command()
        return u * np.nan if self.agent_id == 3 and self.round_number >= 20 else u
"""


@pytest.mark.slow
def test_an_input_that_is_no_number_is_named_and_its_robot_holds(tmp_path):
    result = run_law(tmp_path, BROKEN, "Broken", duration=4.0)
    held = result.metrics["held_steps"]["agent_3"]["held"]
    assert list(held) == ["law gave no usable input"] and held["law gave no usable input"] >= 20
    x = np.array(result.metrics["final_positions_m"])[:, 0]
    assert x[3] == pytest.approx(5.374401941269306 - 0.5 * 1.7)  # moved 1.7 s, from 0.3 s, at 0.5 m/s


def with_parameters(**parameters) -> dict:
    return {**DOC, "guidance": {**DOC["guidance"], "parameters": {**DOC["guidance"]["parameters"], **parameters}}}


@pytest.mark.parametrize(
    ("doc", "named"),
    [
        ({**DOC, "initial": {"positions": [[5.0, 0.0], [2.5, 0.4], [5.3, 0.8], [5.4, 1.2]]}},
         "the MPC cannot start: agents 0 and 1 start 2.5 apart, more than the coupling's 2 (initial.positions"),
        (with_parameters(x_max=5.2), "agent 0 starts at [5.3857], outside |x| <= 5.2"),
        (with_parameters(q=[[1.0, 0.0]]), "guidance.parameters.q must be a square matrix (a list of rows), got 1 row"),
        (with_parameters(q=[[1.0, 0.0], [0.0, 1.0]]), "Q is 2 x 2 but R is 1 x 1"),
        (with_parameters(q=[[-1.0]]), "Q must be positive definite, but its least eigenvalue is -1"),
        (with_parameters(dimension=2, q=[[1.0, 0.0], [0.0, 1.0]], r=[[1.0, 0.5], [0.0, 1.0]]),
         "R must be symmetric"),
        (with_parameters(sample_s=0.25), "sample_s 0.25 s is 2.5 rounds at guidance.rate_hz 10"),
        (with_parameters(sample_s=0.3), "a whole number of at least N = 4"),
        (with_parameters(u_max=1.5), "u_max 1.5 m/s is more than a single_integrator's top speed, 1 m/s"),
        (with_parameters(dimension=3), "dimension must be 1 or 2"),
        (with_parameters(dimension=2, q=[[1.0, 0.0], [0.0, 1.0]], r=[[1.0, 0.0], [0.0, 1.0]], u_max=0.8),
         "u_max 0.8 m/s in each of 2 coordinates, 1.13 m/s diagonally, is more than a single_integrator's"),
        (with_parameters(gain=2.0), "unknown parameter(s) ['gain']"),
        ({**DOC, "graph": "ring"}, "the graph lacks the edge(s) 2 -> 0"),
    ],
)  # fmt: skip
def test_a_scenario_it_cannot_run_is_named(doc, named):
    with pytest.raises(ChoirbotError) as error:
        make_plan(scenario_from_dict(doc), RunOptions())
    assert named in str(error.value)


def test_the_command_line_refuses_an_infeasible_start_with_exit_2(tmp_path):
    path = tmp_path / "infeasible.yaml"
    path.write_text(yaml.safe_dump({**DOC, "initial": {"positions": [[9.0, 0.0], [5.0, 0.4], [5.3, 0.8], [5.4, 1.2]]}}))
    result = subprocess.run([sys.executable, "-m", "choirbot.cli", "run", str(path), "--out", str(tmp_path / "r")],
                            capture_output=True, text=True, timeout=120)  # fmt: skip
    assert result.returncode == 2, result.stdout + result.stderr
    assert "agents 0 and 1 start 4 apart" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "r").exists()

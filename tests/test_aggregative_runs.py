"""The aggregative surveillance end to end (docs/optimisation.md): six single integrators
and six TurtleBot3s end within 5 cm of the centralised optimum (the closed form,
recomputed here from the scenario), the run repeats to the last bit and is the same in
another layout; a scenario it cannot run is named before anything starts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.aggregative import Surveillance
from choirbot.core.scenario import scenario_from_dict
from choirbot.errors import ChoirbotError
from choirbot.runner import run
from choirbot.runner.options import RunOptions
from choirbot.runner.plan import make_plan

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"
DOC = yaml.safe_load((SCENARIOS / "aggregative.yaml").read_text())


def optimum(doc: dict) -> np.ndarray:
    p = doc["guidance"]["parameters"]
    cost = Surveillance(np.array(p["target"]), p["g_int"], p["g_tgt"], p["g_shape"])
    return cost.optimum(np.array(p["intruders"]))


@pytest.mark.slow
def test_integrators_reach_the_optimum_and_repeat_in_every_layout(tmp_path):
    runs = [run(SCENARIOS / "aggregative.yaml", out=tmp_path / layout, plots=False, layout=layout)
            for layout in ("single", "per-agent", "per-node")]  # fmt: skip
    assert all(r.converged for r in runs)
    final = np.array(runs[0].metrics["final_positions_m"])[:, :2]
    assert np.linalg.norm(final - optimum(DOC), axis=1).max() < 0.05
    assert runs[0].metrics["final_max_optimum_distance_m"] < 0.05
    first = (runs[0].folder / "trajectories.csv").read_bytes()
    assert all((r.folder / "trajectories.csv").read_bytes() == first for r in runs[1:])


@pytest.mark.slow
def test_turtlebots_reach_the_optimum(tmp_path):
    result = run(SCENARIOS / "aggregative_turtlebot.yaml", out=tmp_path, plots=False)
    assert result.converged
    final = np.array(result.metrics["final_positions_m"])[:, :2]
    assert np.linalg.norm(final - optimum(DOC), axis=1).max() < 0.05  # the same problem as the integrators'


@pytest.mark.slow
def test_moving_intruders_are_tracked_within_5_cm(tmp_path):
    result = run(SCENARIOS / "aggregative_moving.yaml", out=tmp_path, plots=False)
    assert result.converged  # within 5 cm of the moving optimum for 30 s
    tracking = result.metrics["tracking"]
    assert tracking["max_m_last_half"] < 0.05 and tracking["max_m"] > 1.0  # it started far


def with_parameters(**parameters) -> dict:
    return {**DOC, "guidance": {**DOC["guidance"], "parameters": {**DOC["guidance"]["parameters"], **parameters}}}


@pytest.mark.parametrize(
    ("doc", "named"),
    [
        (with_parameters(g_int=-1.0), "guidance.parameters: the cost's weights must be >= 0"),
        (with_parameters(intruders=[[0.0, 0.0]] * 5), "intruders"),
        (with_parameters(intruder_radius_m=-0.5), "guidance.parameters: the intruders' radius must be >= 0"),
        ({**DOC, "graph": {"adjacency": np.roll(np.eye(6, dtype=int), 1, axis=1).tolist()}}, "must be undirected"),
    ],
)
def test_a_scenario_it_cannot_run_is_named(doc, named):
    with pytest.raises(ChoirbotError, match=None) as error:
        make_plan(scenario_from_dict(doc), RunOptions())
    assert named in str(error.value)

"""Dynamic task assignment end to end (docs/optimisation.md): the scenario's TurtleBot3s
serve their tasks, every solve the team finishes costs what the centralised solver
(``scipy.optimize.linear_sum_assignment``) finds, the same solves in every layout, a
run repeats to the last bit, and a neighbour killed mid-solve ends that solve, named,
without a hang. Also the docs' own small optimisation law, as written there."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.scenario import load_scenario
from choirbot.runner import run

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "choirbot_examples" / "scenarios"
DOCS = ROOT / "docs" / "optimisation.md"

pytestmark = pytest.mark.slow


def judged(metrics: dict) -> list[dict]:
    """The solves the team finished; each checked to be an assignment at the optimum."""
    solves = [s for s in metrics["tasks"]["solves"] if "optimal" in s]
    for s in solves:
        assert s["valid"] and s["optimal"], s
        assert s["cost"] == pytest.approx(s["optimum"], rel=1e-9)
        assert len(set(s["assignment"])) == len(s["assignment"]) == len(s["positions"])  # every robot, no task twice
    return solves


def without_wall(solves: list[dict]) -> list[dict]:
    """Solves without their wall time, which differs from run to run."""
    return [{k: v for k, v in s.items() if k != "wall_s"} for s in solves]


def serving(name: str, serve: int):
    scenario = load_scenario(SCENARIOS / name)
    scenario.tasks = dataclasses.replace(scenario.tasks, serve=serve)
    return scenario


@pytest.fixture(scope="module")
def twice(tmp_path_factory) -> tuple:
    """The scenario run twice, in ``single``."""
    folder = tmp_path_factory.mktemp("task_assignment")
    return tuple(run(SCENARIOS / "task_assignment.yaml", out=folder / name, plots=False) for name in "ab")


def test_the_scenario_serves_its_tasks_optimally_and_repeats_to_the_bit(twice):
    first, again = twice
    assert first.succeeded and first.end_reason == "served 12 tasks"
    tasks = first.metrics["tasks"]
    assert tasks["tasks_served"] == 12 and tasks["all_optimal"]
    assert not [s for s in tasks["solves"] if "failed" in s] and "law_errors" not in first.metrics
    assert any("superseded" in s for s in tasks["solves"])  # tasks served within a few rounds of each other
    solves = judged(first.metrics)
    assert len(solves) >= 6 and max(s["rounds"] for s in solves) / 20.0 <= 1.0  # a solve within 1 s of sim time
    assert len(tasks["distance_m"]) == 4 and min(tasks["distance_m"]) > 1.0
    assert tasks["time_to_assignment_s"]["max"] < 5.0
    assert first.metrics["safety"]["contacts"]["steps"] == 0
    assert (first.folder / "trajectories.csv").read_bytes() == (again.folder / "trajectories.csv").read_bytes()
    assert without_wall(again.metrics["tasks"]["solves"]) == without_wall(tasks["solves"])


@pytest.mark.parametrize("layout", ["per-agent", "per-node"])
def test_every_layout_makes_the_same_solves(twice, tmp_path, layout):
    other = run(serving("task_assignment.yaml", 4), out=tmp_path / layout, plots=False, layout=layout)
    assert other.succeeded and other.metrics["tasks"]["tasks_served"] == 4
    solves = without_wall(judged(other.metrics))
    assert solves and solves == without_wall(judged(twice[0].metrics))[: len(solves)]  # the run's first solves


def test_eight_robots_on_a_sparse_graph(tmp_path):
    result = run(serving("task_assignment_8.yaml", 6), out=tmp_path, plots=False)
    assert result.succeeded and result.metrics["tasks"]["tasks_served"] == 6
    assert not [s for s in result.metrics["tasks"]["solves"] if "failed" in s]
    solves = judged(result.metrics)
    assert solves and all(len(s["positions"]) == 8 for s in solves)


def test_a_neighbour_killed_mid_solve_ends_the_solve_named(tmp_path):
    # agent 0 relays between agents 2 and 3: killed in the first solve's rounds
    result = run(SCENARIOS / "task_assignment.yaml", out=tmp_path, plots=False, kill_agent=0, at=0.3, duration=4.0)
    assert not result.succeeded and "served 0 of 12 tasks" in result.end_reason
    first = result.metrics["tasks"]["solves"][0]
    failed = first["failed"]
    assert failed["agent_2"] == failed["agent_3"] == "no data from agent(s) [0] within 1 s", first  # its neighbours
    assert failed["agent_1"].startswith("agent(s) [2] sent no round of solve 1")  # two hops away
    assert first["acted_on_by"] == []  # every robot holds, none drives on a part of the solve
    assert result.metrics["fault"]["killed"] == "agent_0"
    assert result.metrics["fault"]["others"] == {"agent_1": {"kept_going": False}}


def documented(name: str) -> str:
    match = re.search(rf"<!-- {re.escape(name)} -->\n```\w+\n(.*?)\n```", DOCS.read_text(), re.S)
    assert match, f"{DOCS} shows no {name}"
    return match.group(1) + "\n"


def test_the_docs_optimisation_law_runs_as_written(tmp_path):
    (tmp_path / "gather.py").write_text(documented("gather.py"))
    (tmp_path / "gather.yaml").write_text(documented("gather.yaml"))
    result = run(tmp_path / "gather.yaml", out=tmp_path / "run", plots=False)
    assert result.succeeded
    start = np.array(yaml.safe_load(documented("gather.yaml"))["initial"]["positions"])
    centroid = start.mean(axis=0)
    final = np.array(result.metrics["final_positions_m"])[:, :2]
    assert np.abs(final - (centroid + (start - centroid) / 2)).max() < 0.03  # arrival_m 0.02, consensus's error
    assert all(agent["held"] == {} for agent in result.metrics["held_steps"].values())
    (solve,) = result.metrics["solves"]
    assert set(solve["rounds"].values()) == {100}  # the law's rounds parameter, at every robot


UNANSWERED = """
from std_srvs.srv import Empty

from gather import Gather


class AsksNobody(Gather):
    def arrive(self):  # a service nobody offers: the rounds wait for it, boundedly
        self.call("nobody", self.create_client(Empty, "/nobody"), Empty.Request(), lambda response: None)
"""


def test_a_service_that_never_answers_holds_the_rounds_up_only_boundedly(tmp_path):
    (tmp_path / "gather.py").write_text(documented("gather.py"))
    (tmp_path / "asks.py").write_text(UNANSWERED)
    scenario = yaml.safe_load(documented("gather.yaml"))
    scenario["guidance"]["class"] = "asks:AsksNobody"
    (tmp_path / "asks.yaml").write_text(yaml.safe_dump(scenario))
    result = run(tmp_path / "asks.yaml", out=tmp_path / "run", plots=False)
    assert result.complete and result.metrics["sim_time_s"] >= 19.9  # the run went on to its end
    errors = result.metrics["law_errors"]
    assert len(errors) == 5 and all(": nobody: no answer within " in e for e in errors.values()), errors
    waits = [float(e.split("within ")[1].split(" s")[0]) for e in errors.values()]
    assert all(0.5 <= w < 1.5 for w in waits), waits  # half the exchange's 1 s wait, checked every 0.1 s

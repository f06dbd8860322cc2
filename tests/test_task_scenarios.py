"""A task assignment scenario that cannot be run is refused before anything starts,
naming what is wrong in the scenario's own terms (exit 2 on the command line): first
tasks that cannot all be served, fewer tasks than robots, a task outside the world, a
disconnected graph, no task table; a section of the wrong shape."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from choirbot.core.scenario import scenario_from_dict
from choirbot.errors import ChoirbotError
from choirbot.runner.options import RunOptions
from choirbot.runner.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = yaml.safe_load((ROOT / "choirbot_examples" / "scenarios" / "task_assignment.yaml").read_text())
FIRST = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]


def with_tasks(**tasks) -> dict:
    return {**SCENARIO, "tasks": {**SCENARIO["tasks"], **tasks}}


@pytest.mark.parametrize(
    ("doc", "named"),
    [
        (with_tasks(positions=FIRST, allowed=[[0], [0], [1, 2], [3]]), "cannot all be served at once"),
        (with_tasks(positions=FIRST[:3]), "3 tasks for 4 robots (fewer tasks than robots)"),
        (with_tasks(positions=[*FIRST[:3], [3.5, 0.0]]), "tasks.positions[3] = (3.5, 0) is outside the world"),
        (with_tasks(allowed=[[0]] * 4), "give tasks.positions too"),
        (with_tasks(positions=FIRST, allowed=[[0], [1], [2], [7]]), "tasks.allowed[3] must list robot ids in 0..3"),
        (with_tasks(positions=FIRST, allowed=[[0], [1], [2, 3]]), "each of the 4 first tasks, got 3"),
        (with_tasks(positions=FIRST, allowed=[[0], [1], [2], [True]]), "tasks.allowed[3] must list robot ids"),
        (with_tasks(share=1.5), "tasks.share must be a probability"),
        (with_tasks(serve=0), "tasks.serve must be a whole number >= 1"),
        (with_tasks(bounds=[2, -2]), "tasks.bounds must be [low, high] with low < high"),
        (with_tasks(colour="red"), "tasks: unknown field(s) ['colour']"),
        ({**SCENARIO, "tasks": [1, 2]}, "'tasks' must be a mapping"),
    ],
)
def test_a_bad_task_section_is_named(doc, named):
    with pytest.raises(ChoirbotError) as error:
        scenario_from_dict(doc)
    assert named in str(error.value)


def test_the_law_needs_a_connected_graph_and_a_table():
    apart = {**SCENARIO, "graph": {"edges": [[0, 2], [1, 3]]}}
    with pytest.raises(ChoirbotError, match=r"the graph is not connected: agents \[1, 3\] never hear from agent 0"):
        make_plan(scenario_from_dict(apart), RunOptions())
    one_way = {**SCENARIO, "graph": {"adjacency": [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]}}
    with pytest.raises(ChoirbotError, match=r"agent 0 never hears from agents \[1, 2, 3\]"):
        make_plan(scenario_from_dict(one_way), RunOptions())
    varying = {**SCENARIO, "graph": {"edges": [[0, 2], [0, 3], [1, 2]], "time_varying": {"p": 0.5}}}
    with pytest.raises(ChoirbotError, match="a time-varying graph"):
        make_plan(scenario_from_dict(varying), RunOptions())
    untabled = {k: v for k, v in SCENARIO.items() if k != "tasks"}
    with pytest.raises(ChoirbotError, match="needs a task table: give the scenario a 'tasks' section"):
        make_plan(scenario_from_dict(untabled), RunOptions())


def test_first_tasks_given_are_the_tables_first(tmp_path):
    scenario = scenario_from_dict(with_tasks(positions=FIRST, allowed=[[0, 1], [1], [2, 3], [3, 0]]))
    table = scenario.tasks.table(4)
    assert [t.position for t in table.open] == [tuple(p) for p in FIRST]
    assert [sorted(t.allowed) for t in table.open] == [[0, 1], [1], [2, 3], [0, 3]]
    served = table.serve(1, 1)
    assert served.seq_num == 1 and table.open[1].seq_num == 5  # slot 1's next task, drawn as any other


def test_the_command_line_refuses_it_with_exit_2(tmp_path):
    path = tmp_path / "infeasible.yaml"
    path.write_text(yaml.safe_dump(with_tasks(positions=FIRST, allowed=[[0], [0], [1, 2], [3]])))
    result = subprocess.run([sys.executable, "-m", "choirbot.cli", "run", str(path), "--out", str(tmp_path / "r")],
                            capture_output=True, text=True, timeout=120)  # fmt: skip
    assert result.returncode == 2, result.stdout + result.stderr
    assert "cannot all be served at once" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "r").exists()


def test_a_rehearsal_of_an_optimisation_law_is_refused():
    with pytest.raises(ChoirbotError, match="runs in lockstep only for now"):
        make_plan(scenario_from_dict(SCENARIO), RunOptions(rehearsal=True))

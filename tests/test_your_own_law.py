"""The "write your own law" recipe (docs/writing-a-law.md), end to end, exactly as a user follows it.

The page's law, in a file of a temporary folder outside the repository, its scenario beside it
naming it, and the documented command (``python3 run.py run``, or ``choirbot run``
from the environment): on TurtleBot3s, single integrators and double integrators. The
law's effect is checked from the robots' odometry (``trajectories.csv``).
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.recording import STATE_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
CHOIRBOT = Path(sys.executable).parent / "choirbot"
RUN_PY = [sys.executable, str(ROOT / "run.py"), "run"]  # the README's command

DOCS = ROOT / "docs" / "writing-a-law.md"


def documented(name: str) -> str:
    """The code block that ``docs/writing-a-law.md`` shows as ``name``."""
    text = DOCS.read_text()
    match = re.search(rf"<!-- {re.escape(name)} -->\n```\w+\n(.*?)\n```", text, re.S)
    assert match, f"{DOCS} shows no {name}"
    return match.group(1) + "\n"


LAW, SCENARIO = documented("displacement.py"), yaml.safe_load(documented("displacement.yaml"))
OFFSETS = SCENARIO["guidance"]["parameters"]["offsets"]


def write_scenario(folder: Path, robot: str, law: str, graph: object = "ring") -> Path:
    """The documented law and scenario, for ``robot`` with the class ``law``."""
    (folder / "displacement.py").write_text(LAW)
    scenario = {**SCENARIO, "name": f"displacement-{robot}", "robot": robot, "graph": graph}
    scenario["guidance"] = {**SCENARIO["guidance"], "class": f"displacement:{law}"}
    path = folder / "displacement.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return path


def run(command: list[str], folder: Path, out: Path, *options: str) -> dict:
    """``command`` on the folder's scenario, from the folder; its metrics."""
    result = subprocess.run([*command, "displacement.yaml", *options, "--out", str(out)], cwd=folder,
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads((out / "metrics.json").read_text())


def final_odometry(out: Path) -> np.ndarray:
    """Each robot's last (x, y) as its odometry reported it."""
    rows = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1)
    return rows[-1, 1:].reshape(-1, len(STATE_COLUMNS))[:, :2]


def assert_displacements_within(positions: np.ndarray, tolerance: float) -> None:
    c, n = np.array(OFFSETS), len(OFFSETS)
    for i in range(n):
        j = (i + 1) % n  # the ring's edges
        error = np.linalg.norm((positions[j] - positions[i]) - (c[j] - c[i]))
        assert error < tolerance, (i, j, error, positions)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("robot", "law", "command", "layout", "processes"),
    [
        ("turtlebot3_burger", "DisplacementFormation", RUN_PY, "single", 2),
        ("single_integrator", "DisplacementFormation", RUN_PY, "per-node", 8),  # no controllers
        ("double_integrator", "DampedDisplacementFormation", [str(CHOIRBOT), "run"], "per-agent", 8),
    ],
)
def test_a_law_from_a_file_outside_the_repository_runs_from_its_scenario(
    tmp_path, robot, law, command, layout, processes
):
    folder = tmp_path / "my_research"
    folder.mkdir()
    write_scenario(folder, robot, law)
    out = tmp_path / "run"
    drawn = layout == "single"  # the pictures once: they are drawn from the results alone
    metrics = run(command, folder, out, "--layout", layout, *([] if drawn else ["--no-plots"]))
    assert metrics["converged"] and metrics["law"].endswith(f"my_research/displacement.py:{law}")
    assert metrics["final_max_displacement_error_m"] < 0.05 < metrics["initial_max_displacement_error_m"]
    assert_displacements_within(final_odometry(out), 0.1)
    assert (metrics["processes"], metrics["layout"], metrics["robot"]) == (processes, layout, robot)
    saved = yaml.safe_load((out / "scenario.yaml").read_text())
    assert saved["controller"] == ("none" if robot != "turtlebot3_burger" else saved["controller"])
    for name in ("trajectories.png", "convergence.png", "min_distance.png", "commands.png") if drawn else ():
        assert (out / name).read_bytes()[:4] == b"\x89PNG", name


@pytest.mark.slow
def test_a_time_varying_graph_converges_slower_and_repeats_to_the_last_bit(tmp_path):
    """Each edge of the ring is up in a round with probability 0.8 at each end."""
    varying, static = tmp_path / "varying", tmp_path / "static"
    for folder, graph in ((varying, {"ring": True, "time_varying": {"p": 0.8, "seed": 5}}), (static, "ring")):
        folder.mkdir()
        write_scenario(folder, "single_integrator", "DisplacementFormation", graph=graph)
    finals = []
    for k in range(2):
        metrics = run([str(CHOIRBOT), "run"], varying, tmp_path / f"run{k}", "--no-plots")
        assert metrics["converged"]
        finals.append((metrics["sim_time_s"], metrics["final_positions_m"]))
    assert finals[0] == finals[1]
    assert_displacements_within(final_odometry(tmp_path / "run0"), 0.1)
    fixed = run([str(CHOIRBOT), "run"], static, tmp_path / "static_run", "--no-plots")
    assert fixed["convergence_time_s"] < metrics["convergence_time_s"]


@pytest.mark.slow
def test_the_readme_example_runs_as_written(tmp_path):
    """The front page's consensus law and scenario: a law without a metric runs its
    whole duration, exits 0, and the robots meet."""
    blocks = dict(re.findall(r"```(python|yaml)\n(.*?)```", (ROOT / "README.md").read_text(), re.S))
    (tmp_path / "consensus.py").write_text(blocks["python"])
    (tmp_path / "consensus.yaml").write_text(blocks["yaml"])
    result = subprocess.run([str(CHOIRBOT), "run", "consensus.yaml", "--out", "run"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["end_reason"] == "ran the whole duration_s 10 s of sim time" and "converged" not in metrics
    final = final_odometry(tmp_path / "run")
    assert np.ptp(final, axis=0).max() < 0.05, final


@pytest.mark.slow
def test_unicycles_on_a_time_varying_graph_meet_when_it_switches_slower_than_they_turn(tmp_path):
    """The front page's consensus law on five TurtleBot3s, a complete graph whose edges
    are up with p = 0.5: drawn every 0.1 s of sim time (the default) they gather; drawn
    every round of 100 Hz, their commands flip faster than they turn, and they jitter
    in place (docs/scenarios.md)."""
    from choirbot.runner import run

    blocks = dict(re.findall(r"```(python|yaml)\n(.*?)```", (ROOT / "README.md").read_text(), re.S))
    (tmp_path / "consensus.py").write_text(blocks["python"])
    spread = {}
    for period in (None, 0.01):
        varying = {"p": 0.5, "seed": 7, **({"period_s": period} if period else {})}
        scenario = {"robot": "turtlebot3_burger", "graph": {"complete": True, "time_varying": varying},
                    "initial": {"positions": [[0, 0], [3, 0], [3, 3], [0, 3], [-2, 1]]}, "duration_s": 30,
                    "guidance": {"class": "consensus:Consensus", "parameters": {"gain": 0.5}}}  # fmt: skip
        (tmp_path / "tv.yaml").write_text(yaml.safe_dump(scenario))
        metrics = run(tmp_path / "tv.yaml", out=tmp_path / f"run{period}", plots=False).metrics
        final = np.array(metrics["final_positions_m"])
        spread[period] = float(np.max(np.linalg.norm(final - final.mean(axis=0), axis=1)))
    assert spread[None] < 1.0 and spread[0.01] > 1.5, spread


FOLLOW = """
import numpy as np

from choirbot.guidance import DistributedControlGuidance


class Follow(DistributedControlGuidance):
    def evaluate_velocity(self, neigh_data):
        x_i = self.current_pose.position
        return sum((x_j - x_i for x_j in neigh_data.values()), np.zeros(3))
"""


@pytest.mark.slow
def test_agents_that_hear_or_tell_nobody_run_too(tmp_path):
    """A directed chain 0 -> 1 -> 2: agent 0 hears nobody (it stays), agent 2 tells
    nobody; both follow their in-neighbours to the leader."""
    (tmp_path / "follow.py").write_text(FOLLOW)
    (tmp_path / "chain.yaml").write_text(
        "robot: single_integrator\ngraph: {adjacency: [[0, 1, 0], [0, 0, 1], [0, 0, 0]]}\n"
        "initial: {positions: [[0, 0], [2, 0], [2, 2]]}\nguidance: {class: 'follow:Follow'}\nduration_s: 10\n"
    )
    result = subprocess.run([str(CHOIRBOT), "run", "chain.yaml", "--out", "run"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    final = final_odometry(tmp_path / "run")
    np.testing.assert_allclose(final, np.zeros((3, 2)), atol=0.05)

"""The "bring your own robot" recipe (docs/writing-a-robot.md), end to end, as a user follows it.

The page's robot model and its world, in a file of a temporary folder outside the
repository, its scenario beside it naming it, and the documented commands: the
flagship's law, with the safety filter, and as a rehearsal. What the robots did is read
from their odometry (``trajectories.csv``) and the run's metrics; the model's loading and
its errors, and a model an installed package registers, are tested directly.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from choirbot.core.naming import agent_namespace
from choirbot.core.recording import STATE_COLUMNS
from choirbot.core.robots import ROBOTS, registered, robot_model
from choirbot.core.scenario import load_scenario
from choirbot.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
RUN_PY = [sys.executable, str(ROOT / "run.py"), "run"]  # the README's command
DOCS = ROOT / "docs" / "writing-a-robot.md"


def documented(name: str) -> str:
    """The code block that ``docs/writing-a-robot.md`` shows as ``name``."""
    match = re.search(rf"<!-- {re.escape(name)} -->\n```\w+\n(.*?)\n```", DOCS.read_text(), re.S)
    assert match, f"{DOCS} shows no {name}"
    return match.group(1) + "\n"


ROBOT, SCENARIO = documented("omni_robot.py"), documented("omni.yaml")


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """The user's folder, outside the repository: the page's two files."""
    mine = tmp_path / "my_robots"
    mine.mkdir()
    (mine / "omni_robot.py").write_text(ROBOT)
    (mine / "omni.yaml").write_text(SCENARIO)
    return mine


def run(folder: Path, out: Path, *options: str) -> dict:
    """The documented command on the folder's scenario, from the folder; its metrics."""
    result = subprocess.run([*RUN_PY, "omni.yaml", *options, "--out", str(out)], cwd=folder, capture_output=True,
                            text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads((out / "metrics.json").read_text())


def speeds(out: Path) -> np.ndarray:
    """Each robot's speed at each sample, from its odometry (T, N): a holonomic robot's
    ``v`` is its speed."""
    rows = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1)
    return rows[:, 1:].reshape(len(rows), -1, len(STATE_COLUMNS))[:, :, STATE_COLUMNS.index("v")]


@pytest.mark.slow
def test_a_robot_from_a_file_outside_the_repository_runs_the_flagship_law(folder, tmp_path):
    out = tmp_path / "run"
    metrics = run(folder, out)
    assert metrics["converged"] and metrics["final_max_edge_error_m"] < 0.05 < metrics["initial_max_edge_error_m"]
    reference = f"{folder.resolve()}/omni_robot.py:OMNI"
    assert metrics["robot"] == reference == yaml.safe_load((out / "scenario.yaml").read_text())["robot"]
    v = speeds(out)
    assert 0.39 < v.max() <= 0.4 + 1e-9  # its world held it at its speed limit, never over it
    for name in ("trajectories.png", "edge_errors.png", "commands.png", "plot.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG", name


@pytest.mark.slow
def test_the_safety_filter_runs_on_a_user_s_robots(folder, tmp_path):
    """Each robot's filter, from its model (three footprint radii apart, within its
    speed limit): the law's commands, far above the limit at the start, are cut to it,
    which is no deadlock."""
    out = tmp_path / "run"
    metrics = run(folder, out, "--safety", "on", "--no-plots")
    assert metrics["converged"] and metrics["final_max_edge_error_m"] < 0.05
    filters = metrics["safety"]["filter"]
    assert filters["distance_m"] == pytest.approx(0.45) and filters["deadlocks"] == 0
    assert set(filters["agents"]) == {agent_namespace(i) for i in range(6)} and filters["changed"] > 0
    assert metrics["min_pairwise_distance_m"] > 0.45 and speeds(out).max() <= 0.4 + 1e-9


@pytest.mark.slow
def test_a_user_s_robot_rehearses_a_deployment(folder, tmp_path):
    """Real time, each agent in its own process on timers, judged from the motion-capture
    stand-in, each robot behind its watchdog (a zero velocity stops it)."""
    metrics = run(folder, tmp_path / "run", "--rehearsal", "--no-plots")
    assert metrics["converged"] and metrics["final_max_edge_error_m"] < 0.05
    rehearsal = metrics["rehearsal"]
    assert rehearsal["judged_from"] == "/vrpn_mocap/<ns>/pose" and metrics["layout"] == "per-agent"
    watchdogs = rehearsal["watchdogs"]
    assert set(watchdogs) == {agent_namespace(i) for i in range(6)}
    assert all(w["forwarded"] > 0 for w in watchdogs.values())


def test_a_model_is_named_as_a_law_is_and_its_errors_name_the_field(folder):
    sc = load_scenario(folder / "omni.yaml")
    assert sc.model.name == "omni" and sc.model.modes == ("rigid",) and sc.robot.endswith("omni_robot.py:OMNI")
    assert sc.safety is None and sc.controller is None  # it takes its law's velocity itself
    (folder / "bad.py").write_text(ROBOT.replace("max_speed=0.4", "max_speed=0.0") + "\nclass NotAModel:\n    pass\n")
    cases = {
        "bad:OMNI": "robot model 'omni': max_speed must be a positive number, got 0.0",
        "bad:OmniWorld": "robot 'bad:OmniWorld' is the class OmniWorld, not a choirbot.core.robots.RobotModel",
        "bad:nothing": "module bad (",
        "nowhere:OMNI": "no nowhere.py next to the scenario",
        "bad.py:NotAModel": "is the class NotAModel",
    }
    for reference, named in cases.items():
        with pytest.raises(ScenarioError, match=re.escape(named)):
            robot_model(reference, folder)
    (folder / "bad2.py").write_text("from choirbot.core.robots import RobotModel\nOMNI = 3\n")
    with pytest.raises(ScenarioError, match=re.escape("robot 'bad2:OMNI' is a int, not a choirbot.core.robots")):
        robot_model("bad2:OMNI", folder)
    with pytest.raises(ScenarioError, match=re.escape("is the class RobotModel, not a choirbot.core.robots.RobotModel "
                                                      "(name a model: an instance of it)")):  # fmt: skip
        robot_model("bad2:RobotModel", folder)


def test_an_installed_package_registers_its_robots_by_name(folder, tmp_path):
    """An entry point of the group ``choirbot.robots``, as pip installs one: the
    scenario names the robot by its registered name."""
    site = tmp_path / "site"
    info = site / "my_robots-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my_robots\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[choirbot.robots]\nomni = omni_robot:OMNI\n")
    (site / "omni_robot.py").write_text(ROBOT)
    (folder / "omni.yaml").write_text(SCENARIO.replace("robot: omni_robot:OMNI", "robot: omni"))
    (folder / "omni_robot.py").unlink()  # only the installed one
    probe = (
        "import sys; from choirbot.core.robots import registered; from choirbot.core.scenario import load_scenario; "
        "sc = load_scenario(sys.argv[1]); print(sc.robot, sc.model.name, sc.model.max_speed, registered())"
    )
    result = subprocess.run([sys.executable, "-c", probe, str(folder / "omni.yaml")], capture_output=True, text=True,
                            timeout=60, env={"PYTHONPATH": str(site), "PATH": ""})  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.split()[:3] == ["omni", "omni", "0.4"] and "'omni'" in result.stdout
    assert "omni" not in registered()  # not installed here


def test_the_toolbox_s_own_models_are_registered_by_name():
    assert list(ROBOTS) == ["turtlebot3_burger", "single_integrator", "crazyflie", "double_integrator"]
    assert set(ROBOTS) <= set(registered())
    for name, model in ROBOTS.items():
        assert robot_model(name) == (model, name)
        model.check()

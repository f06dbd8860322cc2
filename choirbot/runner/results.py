"""A run's results folder, its files written and read back: ``metrics.json``,
``trajectories.csv``, the scenario as run, and a recording (MCAP) of one."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from choirbot.core.recording import STATE_COLUMNS
from choirbot.core.run_data import RunData
from choirbot.core.scenario import Scenario, load_scenario
from choirbot.core.task_metrics import task_marks
from choirbot.errors import ChoirbotError
from choirbot.runner.laws import Law, resolve_law

METRICS_FILE = "metrics.json"
TRAJECTORIES_FILE = "trajectories.csv"
SCENARIO_FILE = "scenario.yaml"
PARAMS_FILE = "params.yaml"
LOGS = "logs"
#: Where the run's processes hand over their figures (:mod:`choirbot.ros.figures`).
FIGURES = Path(LOGS) / "figures"


def write_metrics(folder: Path, metrics: dict) -> Path:
    path = folder / METRICS_FILE
    path.write_text(json.dumps(metrics, indent=2) + "\n")
    return path


def write_trajectories(folder: Path, times: np.ndarray, states: np.ndarray, namespaces: list[str]) -> Path:
    """One row per sample: t, then each robot's state (:data:`STATE_COLUMNS`)."""
    path = folder / TRAJECTORIES_FILE
    header = ["t"] + [f"{ns}_{q}" for ns in namespaces for q in STATE_COLUMNS]
    rows = np.column_stack([times, states.reshape(len(times), -1)])
    # every digit: the file holds the samples exactly (lockstep runs repeat to the bit)
    np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return path


def read_bag(path: Path, scenario_file: Path | None = None) -> RunData:
    """A recording's odometry, with the scenario (default: ``scenario.yaml`` beside the bag)."""
    from choirbot.ros.bag import odometry_samples

    scenario_file = scenario_file or path.parent / SCENARIO_FILE
    if not scenario_file.exists():
        raise ChoirbotError(f"{scenario_file} not found: give the run's scenario with --scenario")
    scenario, law = _scenario(scenario_file)
    times, states = odometry_samples(path, scenario.robots, holonomic=not scenario.model.unicycle)
    return RunData(times, states, scenario, law.convergence, scenario.tolerance_m)


def read_run(folder: Path) -> RunData:
    """A results folder's samples and scenario, for plotting it again."""
    for name in (TRAJECTORIES_FILE, SCENARIO_FILE):
        if not (folder / name).exists():
            raise ChoirbotError(f"{folder / name} not found: is {folder} the results folder of a run?")
    rows = np.atleast_2d(np.loadtxt(folder / TRAJECTORIES_FILE, delimiter=",", skiprows=1))
    scenario, law = _scenario(folder / SCENARIO_FILE)
    states = rows[:, 1:].reshape(len(rows), -1, len(STATE_COLUMNS))
    metrics = folder / METRICS_FILE
    tasks = json.loads(metrics.read_text()).get("tasks") if metrics.exists() else None
    marks = tuple(task_marks(tasks)) if tasks else ()  # a task assignment's, drawn too
    return RunData(rows[:, 0], states, scenario, law.convergence, scenario.tolerance_m, marks)


def _scenario(path: Path) -> tuple[Scenario, Law]:
    scenario = load_scenario(path)
    try:
        return scenario, resolve_law(scenario)
    except ChoirbotError as exc:
        raise ChoirbotError(f"{path}: {exc}") from None

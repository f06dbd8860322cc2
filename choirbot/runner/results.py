"""A run's results folder, its files written and read back: ``metrics.json``,
``trajectories.csv``, the scenario as run, and a recording (MCAP) of one.

Results are written whole or not at all (:func:`write_atomically`): a run killed while
it writes, or a disk that fills, leaves no half-written file. A folder that cannot be
written (a full or read-only disk) is a :class:`ResultsError` that names it.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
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
#: What of it the agent hosts read: the world's nodes' (:func:`~choirbot.runner.rosparams.world_parameters`).
WORLD_PARAMS_FILE = "logs/world_params.yaml"
LOGS = "logs"
#: Where the run's processes hand over their figures (:mod:`choirbot.ros.figures`).
FIGURES = Path(LOGS) / "figures"
#: What an unfinished :func:`write_atomically` leaves (a run killed while it wrote).
PART_FILES = ".*.part"


class ResultsError(ChoirbotError):
    """Raised when a run's results cannot be written: the folder, and why (its disk full
    or read-only, ...)."""


@contextmanager
def writing(folder: Path) -> Iterator[None]:
    """The block's failures to write under ``folder`` as :class:`ResultsError`."""
    try:
        yield
    except OSError as exc:
        where = exc.filename or folder
        raise ResultsError(f"cannot write the results in {where}: {exc.strerror or exc}") from None


def write_atomically(path: Path, data: str | bytes) -> Path:
    """``path`` holds ``data`` whole, or what it held before: written beside it, then
    renamed over it.

    :raises ResultsError: when it cannot be written.
    """
    part = path.with_name(f".{path.name}.{os.getpid()}.part")
    with writing(path):
        try:
            with open(part, "wb") as f:
                f.write(data.encode() if isinstance(data, str) else data)
                f.flush()
                os.fsync(f.fileno())
            os.replace(part, path)
        except BaseException:
            part.unlink(missing_ok=True)
            raise
    return path


def write_metrics(folder: Path, metrics: dict) -> Path:
    return write_atomically(folder / METRICS_FILE, json.dumps(metrics, indent=2) + "\n")


def write_trajectories(folder: Path, times: np.ndarray, states: np.ndarray, namespaces: list[str]) -> Path:
    """One row per sample: t, then each robot's state (:data:`STATE_COLUMNS`)."""
    header = ["t"] + [f"{ns}_{q}" for ns in namespaces for q in STATE_COLUMNS]
    rows = np.column_stack([times, states.reshape(len(times), -1)])
    text = io.StringIO()
    # every digit: the file holds the samples exactly (lockstep runs repeat to the bit)
    np.savetxt(text, rows, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return write_atomically(folder / TRAJECTORIES_FILE, text.getvalue())


def read_bag(path: Path, scenario_file: Path | None = None) -> RunData:
    """A recording's odometry, with the scenario (default: ``scenario.yaml`` beside the bag)."""
    from choirbot.ros.bag import odometry_samples

    scenario_file = scenario_file or path.parent / SCENARIO_FILE
    if not scenario_file.exists():
        raise ChoirbotError(f"{scenario_file} not found: give the run's scenario with --scenario")
    scenario, law = _scenario(scenario_file)
    times, states = odometry_samples(path, scenario.robots, holonomic=scenario.model.holonomic)
    return RunData(times, states, scenario, law.convergence, scenario.tolerance_m)


def read_run(folder: Path, run_of: tuple[Scenario, Law] | None = None) -> RunData:
    """A results folder's samples and scenario (or ``run_of``, its scenario and law as
    :func:`run_scenario` read them before), for plotting it again."""
    for name in (TRAJECTORIES_FILE, SCENARIO_FILE):
        if not (folder / name).exists():
            raise ChoirbotError(f"{folder / name} not found: is {folder} the results folder of a run?")
    rows = np.atleast_2d(np.loadtxt(folder / TRAJECTORIES_FILE, delimiter=",", skiprows=1))
    scenario, law = run_of or run_scenario(folder)
    states = rows[:, 1:].reshape(len(rows), -1, len(STATE_COLUMNS))
    metrics = folder / METRICS_FILE
    tasks = json.loads(metrics.read_text()).get("tasks") if metrics.exists() else None
    marks = tuple(task_marks(tasks)) if tasks else ()  # a task assignment's, drawn too
    return RunData(rows[:, 0], states, scenario, law.convergence, scenario.tolerance_m, marks)


def run_scenario(folder: Path) -> tuple[Scenario, Law]:
    """A results folder's scenario, and its law (loaded: its convergence)."""
    return _scenario(folder / SCENARIO_FILE)


def _scenario(path: Path) -> tuple[Scenario, Law]:
    scenario = load_scenario(path)
    try:
        return scenario, resolve_law(scenario)
    except ChoirbotError as exc:
        raise ChoirbotError(f"{path}: {exc}") from None

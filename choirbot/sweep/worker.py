"""What a Dask worker does with one run of a sweep: run it with the runner's API
(:func:`choirbot.runner.run`) in its own process, and return its row.

A task is a plain mapping (it travels to workers on other machines): the run's
identity, its scenario document, the runner's options, the results folder, and the
code version the sweep was keyed with, which the worker checks against its own.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from choirbot.core.auth import KEY_FILE_VARIABLE
from choirbot.errors import ChoirbotError
from choirbot.sweep.table import failed_row, row_of
from choirbot.sweep.version import code_version

if TYPE_CHECKING:
    from choirbot.sweep.spec import SweepRun

#: What would put two runs on one DDS domain, let them hear another host's, or give them
#: one team key: a sweep's runs each claim a free domain of their own, discover on their
#: own host only, and make a key of their own.
SET_ASIDE = ("ROS_DOMAIN_ID", "ROS_STATIC_PEERS", "ROS_AUTOMATIC_DISCOVERY_RANGE", KEY_FILE_VARIABLE)


def task_of(run: SweepRun, folder: Path, scenario_folder: Path, version: str) -> dict[str, Any]:
    """A run as a task for :func:`run_task`."""
    return {"index": run.index, "repeat": run.repeat, "key": run.key, "values": dict(run.values),
            "scenario": dict(run.scenario), "options": dict(run.options), "folder": str(folder),
            "scenario_folder": str(scenario_folder), "code_version": version}  # fmt: skip


def identity(task: Mapping[str, Any]) -> dict[str, Any]:
    """What names a task's run in its row."""
    return {"run": task["index"], "repeat": task["repeat"], "key": task["key"], "values": task["values"]}


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one task here; its row, a failure recorded in it (a run that fails is a result)."""
    from choirbot.runner.api import run
    from choirbot.sweep.spec import build_scenario

    scenario_folder = Path(task["scenario_folder"])
    mine = code_version(scenario_folder)
    row = {**identity(task), "folder": task["folder"], "host": socket.gethostname(), "worker": _worker(),
           "code_version": mine}  # fmt: skip
    if mine != task["code_version"]:
        reason = (f"{row['host']} runs another version of the code ({mine}, the sweep's is {task['code_version']}): "
                  "install the same on every worker")  # fmt: skip
        return {**failed_row(reason), **row}
    try:
        with own_dds():
            result = run(build_scenario(task["scenario"], scenario_folder), out=task["folder"], **task["options"])
    except ChoirbotError as exc:
        return {**failed_row(str(exc)), **row}
    c = result.plan.convergence
    return {**row_of(result.metrics, None if c is None else c.key), **row}


def _worker() -> str:
    """The Dask worker's address ("" outside one)."""
    from distributed import get_worker

    try:
        return get_worker().address
    except ValueError:
        return ""


@contextmanager
def own_dds() -> Iterator[None]:
    """The block without :data:`SET_ASIDE` in the environment, which then is as it was."""
    saved = {k: os.environ.pop(k) for k in SET_ASIDE if k in os.environ}
    try:
        yield
    finally:
        os.environ.update(saved)

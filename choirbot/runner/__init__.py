"""What replaces ``ros2 launch``: run a scenario end to end, from Python or the command line.

    from choirbot.runner import run
    result = run("scenario.yaml", layout="per-agent")   # a RunResult

Its modules, in the order a run goes through them: ``options`` (the runner's options,
each checked), ``plan`` (the scenario and the options checked once into an immutable
plan), ``api`` (``run``: the results folder, the
DDS domain, signals, the environment), ``session`` (one run's parts put together),
``supervisor`` (its processes), ``monitor`` (the runner's node on the team's graph),
``readiness`` (when the graph is complete), ``stepping`` (the loop to the run's end),
``faults`` (fault injection), ``flight`` (a flying team's landing), ``watchers`` (markers, Foxglove, the window, the
recorder), ``report`` and ``results`` (the results folder), ``drawing`` (its pictures); and what the processes
run: ``agents`` (the agent host), ``laws``, ``parameters``, ``rosparams``,
``processes``, ``isolation``, ``kernels``. Loaded when first used: ``import choirbot.runner`` costs
nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from choirbot.runner.api import RunResult, run
    from choirbot.runner.events import RunEvent
    from choirbot.runner.options import OptionError, RunOptions

__all__ = ["OptionError", "RunEvent", "RunOptions", "RunResult", "run"]
_HOMES = {"run": "api", "RunResult": "api", "RunEvent": "events", "RunOptions": "options", "OptionError": "options"}


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        from importlib import import_module

        return getattr(import_module(f"choirbot.runner.{_HOMES[name]}"), name)
    raise AttributeError(f"module 'choirbot.runner' has no attribute {name!r}")

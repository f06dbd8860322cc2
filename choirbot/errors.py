"""Exceptions of the toolbox, each raised with the offending name and value."""

from __future__ import annotations

import traceback
from pathlib import Path


class ChoirbotError(Exception):
    """Base class: every error the toolbox raises on purpose."""


class ScenarioError(ChoirbotError, ValueError):
    """Raised when a scenario (graph, distances, poses, gains, rates) is inconsistent."""


class ParameterError(ChoirbotError, ValueError):
    """Raised when a node's ROS parameter is missing or has the wrong type or value."""


def where_it_failed(exc: BaseException, caller: str) -> str:
    """The exception and the innermost line that raised it outside ``caller`` (the
    file that called the user's code) and importlib: in the user's code, named for them."""
    mine = Path(caller).resolve()
    frames = traceback.extract_tb(exc.__traceback__)
    theirs = [f for f in frames if "importlib" not in f.filename and Path(f.filename).resolve() != mine]
    at = f" ({theirs[-1].filename}, line {theirs[-1].lineno})" if theirs else ""
    return f"{type(exc).__name__}: {exc}{at}"

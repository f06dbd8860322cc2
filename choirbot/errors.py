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


def where_it_failed(exc: BaseException, caller: str, users: str | None = None) -> str:
    """The exception and the line that raised it, named for the user: the innermost in
    the file ``users`` (their law's, when known: not a line inside numpy that their code
    called), else the innermost outside ``caller`` (the file that called their code)
    and importlib."""
    mine = Path(caller).resolve()
    frames = traceback.extract_tb(exc.__traceback__)
    theirs = [f for f in frames if "importlib" not in f.filename and Path(f.filename).resolve() != mine]
    if users is not None:
        theirs = [f for f in theirs if Path(f.filename).resolve() == Path(users).resolve()] or theirs
    at = f" ({theirs[-1].filename}, line {theirs[-1].lineno})" if theirs else ""
    return f"{type(exc).__name__}: {exc}{at}"

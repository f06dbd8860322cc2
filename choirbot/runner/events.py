"""What a run tells as it goes: events to a callback of the caller's, and to ``logging``.

The runner prints nothing itself. Every event is logged on the ``choirbot.runner``
logger (warnings as warnings) and handed to the caller's ``on_event``, if any: the
command line prints them (:mod:`choirbot.cli.run`), a notebook may draw them.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

LOGGER = logging.getLogger("choirbot.runner")
LOGGER.addHandler(logging.NullHandler())  # silent unless the application configures logging

#: ``note``: a line worth showing (what the law says of the scenario, the DDS domain,
#: start-up done, a fault injected); ``started``: the run's header (``data``: its
#: scenario, law, team (``n``, ``robot``), layout and folder); ``progress``: a sample (``data``: ``t``,
#: ``duration``, ``metric`` (words and value, or ""), ``min_distance``, ``rtf``), about
#: one a wall second (five on a terminal, see :class:`Events`); ``warning``: something
#: the run went on despite; ``ended``: why the run ended, before it stops its processes
#: (``data["outcome"]``: ``done``, ``interrupted`` or ``failed``).
Kind = Literal["note", "started", "progress", "warning", "ended"]


@dataclass(frozen=True)
class RunEvent:
    kind: Kind
    message: str
    data: Mapping[str, Any] = field(default_factory=dict)


class Events:
    """Where a run's events go. ``progress_period_s``: wall seconds between progress
    events (the command line asks for 0.2 on a terminal, where it redraws one line)."""

    def __init__(self, on_event: Callable[[RunEvent], None] | None, progress_period_s: float = 1.0) -> None:
        self.on_event = on_event
        self.progress_period_s = progress_period_s

    def emit(self, kind: Kind, message: str, **data: Any) -> None:
        level = {"warning": logging.WARNING, "progress": logging.DEBUG}.get(kind, logging.INFO)
        LOGGER.log(level, message)
        if self.on_event is not None:
            self.on_event(RunEvent(kind, message, data))

    def note(self, message: str) -> None:
        self.emit("note", message)

    def warning(self, message: str) -> None:
        self.emit("warning", message)

"""Figures a process hands over to the run that started it, in a file, not in its log:
what its nodes counted as they stopped (messages published, late steps, contacts,
what each safety filter and watchdog did), and when it is ready (the recorder has
matched every publisher, the window is open).

Here is the mechanism, and the kinds of figures of the nodes' common machinery; each
layer above keeps the kinds it hands over (:mod:`choirbot.guidance.figures`,
:mod:`choirbot.safety.figures`, :mod:`sim_bridge.figures`), and the runner, above
them all, takes them from there.

The runner names a folder in :data:`FIGURES_VARIABLE`; each process appends its
figures there to a file of its own, one JSON object a line. A process started without
it (by hand, or an agent on another machine) hands over nothing; its logs say the
same in words.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

#: The folder a run's processes write their figures to.
FIGURES_VARIABLE = "CHOIRBOT_FIGURES_DIR"

# The kinds of figures, each a dict merged over the run's processes:
#: messages each node published, by topic (the runner reconciles them with a recording's);
PUBLISHED = "published message counts"
#: the commands an agent's node dropped (a controller's, a safety filter's, a
#: watchdog's), by the topic they came on, then by reason (:mod:`choirbot.ros.signed`);
REJECTED_COMMANDS = "rejected commands"
#: the nodes a fault destroyed in a process that goes on (``single``), by namespace:
#: the runner's sign that they are gone, which the graph gives only as discovery allows;
DESTROYED = "destroyed nodes"
#: in lockstep groups, by the group's states' topic: the wall seconds from its first
#: step's states to its last's, and those its process was not waiting for work;
GROUP_BUSY = "group busy"
#: The kind of figures that say a process is ready (``{"recorder": true}``, ...).
READY = "ready"
#: ... and when each process had created its nodes (by pid: monotonic seconds, the
#: same clock in every process of a machine), so the runner can tell what start-up
#: spent in discovery.
NODES_UP = "nodes up"
#: ... and those that say it failed (``{"viewer": "TypeError: ..."}``).
FAILED = "failed"


def hand_over(kind: str, figures: Mapping[str, Any]) -> None:
    """Add ``figures`` (JSON-able, keyed by topic, agent or process) to this process's
    ``kind``, if a run asked for them. One write of one line: a process killed
    meanwhile leaves at most its last line unfinished. A folder that cannot take it (its
    disk full) costs the run these figures, said on stderr, never the node: a robot's
    node goes on, and the runner names the disk."""
    folder = os.environ.get(FIGURES_VARIABLE)
    if not folder:
        return
    line = json.dumps({"kind": kind, "figures": dict(figures)}, sort_keys=True) + "\n"
    try:
        fd = os.open(Path(folder) / f"{os.getpid()}.jsonl", os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line.encode())
        finally:
            os.close(fd)
    except OSError as exc:
        print(f"warning: the run's {kind} figures were not handed over to {folder}: {exc.strerror}", file=sys.stderr)


class FiguresTail:
    """The records handed over to ``folder``, read as they come in: each look reads only
    what was added since the last."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._read: dict[Path, int] = {}  # bytes of each file taken
        #: Every kind's figures so far, merged over the processes.
        self.merged: dict[str, dict[str, Any]] = {}

    def new(self) -> list[tuple[str, dict[str, Any]]]:
        """Each complete new line's kind and figures (merged into :attr:`merged` too)."""
        records = []
        for path in sorted(self.folder.glob("*.jsonl")):
            start = self._read.get(path, 0)
            if path.stat().st_size <= start:
                continue
            with open(path, "rb") as f:
                f.seek(start)
                chunk = f.read()
            complete = chunk[: chunk.rfind(b"\n") + 1]  # an unfinished line waits for its end
            self._read[path] = start + len(complete)
            for line in complete.decode(errors="replace").splitlines():
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:  # the unfinished line of a killed process
                    continue
                records.append((record["kind"], record["figures"]))
                self.merged.setdefault(record["kind"], {}).update(record["figures"])
        return records


def read_figures(folder: Path) -> dict[str, dict[str, Any]]:
    """Every kind's figures handed over to ``folder``, merged over its processes."""
    tail = FiguresTail(folder)
    tail.new()
    return tail.merged

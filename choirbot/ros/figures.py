"""Figures a process hands over to the run that started it, in a file, not in its log:
what its nodes counted as they stopped (messages published, late steps, contacts,
what each safety filter and watchdog did), and when it is ready (the recorder has
matched every publisher, the window is open).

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
#: the lockstep steps each robot was late for, by robot (the simulator's);
LATE_STEPS = "lockstep late steps"
#: a paced run's pace (the simulator's): its target (sim s per wall s) and where its
#: clock was on the wall clock (:class:`choirbot.core.pace.PaceLog`);
PACE = "pace"
#: the robots' contacts (the simulator's): clock steps with any contact, pairs in
#: contact summed over steps, and distinct pairs that ever touched;
CONTACTS = "contacts"
#: each flyer's flight (the simulator's): the phases it went through, (sim time, phase),
#: by robot, and the physics steps in which a motor's thrust was clamped;
FLIGHT = "flight"
#: what each safety filter did, by agent;
SAFETY_FILTER = "safety filter"
#: what each robot's watchdog did, by robot;
WATCHDOG = "watchdog counts"
#: each agent's rounds: how many its law gave a usable input for, how many it held and why;
HELD_STEPS = "held steps"
#: the neighbours' messages each agent dropped, by agent, then by the neighbour's
#: topic, then by reason (forged, replayed, unsigned, invalid, ...: docs/faults.md);
REJECTED = "rejected messages"
#: the commands an agent's node dropped (a controller's, a safety filter's, a
#: watchdog's), by the topic they came on, then by reason (:mod:`choirbot.ros.signed`);
REJECTED_COMMANDS = "rejected commands"
#: as it happens, the first time an agent's law gives no usable input, or raises (by
#: "agent_i reason": the agent, the reason, what it gave or raised, the sim time), so
#: that the run says so at once;
LAW_HOLDS = "law holds"
#: ... and when an agent's law has given no usable input in any round of its first
#: ``LAW_FAILING_S`` (by agent: what it gave, or raised, and the sim time of that round):
#: the run ends once every agent's has;
LAW_FAILING = "law failing"
#: each agent's part in each solve of an optimisation law, by "agent_i solve s"
#: (:mod:`choirbot.guidance.optimization`): its rounds, and what the law adds;
SOLVES = "solves"
#: what an optimisation law's code outside its solves got wrong (an answer it could
#: not take, a service that did not answer), by "agent_i at t = T s";
LAW_ERRORS = "law errors"
#: what an optimisation law reports of its own work as its node stops, by agent (an
#: MPC's QP times: :meth:`choirbot.guidance.OptimizationGuidance.law_figures`);
LAW_FIGURES = "law figures"
#: a task table's lists, by "label L", and the tasks served, by "task q" (the robot,
#: and the sim time its report was for);
TASKS = "tasks"
#: the nodes a fault destroyed in a process that goes on (``single``), by namespace:
#: the runner's sign that they are gone, which the graph gives only as discovery allows;
DESTROYED = "destroyed nodes"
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

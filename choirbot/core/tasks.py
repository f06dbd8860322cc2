"""The task table of a dynamic assignment (ChoiRbot's ``PositionTaskTable``), in plain
numpy: N open tasks at positions, each servable by some of the N robots; a served task's
slot gets a new task.

Made to repeat to the last bit whatever order the robots report in: a task is drawn
from (the table's seed, its slot, how many tasks that slot has held) alone, and its
``seq_num`` is ``slot + N * that count``, so two tasks served at one step give the same
table in either order. Each task may be served by a random share of the robots (ChoiRbot
draws each robot with probability 0.5), and always by the robot of its slot's number,
so that every table can be assigned (the robots of the slots are a perfect matching).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from choirbot.core.naming import agent_namespace
from choirbot.errors import ChoirbotError, ScenarioError


class TaskError(ChoirbotError):
    """Raised when a robot reports a task it cannot have served."""


@dataclass(frozen=True)
class Task:
    """An open task: its ``slot`` among the open tasks (ChoiRbot's ``id``), its
    ``seq_num`` (never reused), where it is (m) and which robots may serve it."""

    slot: int
    seq_num: int
    position: tuple[float, float]
    allowed: frozenset[int]


def draw_task(seed: int, slot: int, count: int, n: int, bounds: tuple[float, float], share: float) -> Task:
    """The ``count``-th task of ``slot`` in a table of ``n`` slots: a position uniform in
    ``bounds`` (both axes, m), every robot allowed with probability ``share``, and robot
    ``slot`` always."""
    rng = np.random.default_rng([seed, slot, count])
    x, y = rng.uniform(bounds[0], bounds[1], 2)
    draws = rng.random(n)
    allowed = frozenset(i for i in range(n) if draws[i] < share or i == slot)
    return Task(slot, slot + n * count, (float(x), float(y)), allowed)


class TaskTable:
    """The open tasks, one per slot, and what was served.

    :param n: robots, and open tasks at any time.
    :param total: tasks issued in all (the first ``n`` included); a slot whose task is
        served once they are all issued stays empty.
    :param bounds: where tasks appear, on both axes (m): ChoiRbot's [-3, 3].
    :param share: the chance that a robot may serve a task (besides its slot's robot).
    :param first: the first task of each slot, when given rather than drawn.
    """

    def __init__(self, n: int, *, seed: int = 0, total: int | None = None, bounds: tuple[float, float] = (-3.0, 3.0),
                 share: float = 1.0, first: list[Task] | None = None) -> None:  # fmt: skip
        if n < 1:
            raise ValueError(f"a task table needs at least one robot, got {n}")
        if total is not None and total < n:
            raise ValueError(f"total ({total}) must be at least the {n} tasks open at the start")
        if not bounds[0] < bounds[1]:
            raise ValueError(f"bounds must be (low, high) with low < high, got {bounds}")
        if not 0 <= share <= 1:
            raise ValueError(f"share must be a probability, got {share}")
        self.n, self.seed, self.total, self.bounds, self.share = n, seed, total, bounds, share
        self.counts = [0] * n  # tasks each slot has held
        self.open: list[Task | None] = list(first) if first is not None else [self._draw(slot) for slot in range(n)]
        if first is not None:
            self.counts = [1] * n
        self.served: list[tuple[int, Task]] = []  # (robot, task), in the order reported
        #: Which issue of the list this is: it grows each time the list changes.
        self.label = 1

    @property
    def issued(self) -> int:
        return sum(self.counts)

    def _draw(self, slot: int) -> Task:
        task = draw_task(self.seed, slot, self.counts[slot], self.n, self.bounds, self.share)
        self.counts[slot] += 1
        return task

    def tasks_for(self, robot: int) -> list[Task]:
        """The open tasks ``robot`` may serve."""
        return [t for t in self.open if t is not None and robot in t.allowed]

    def serve(self, robot: int, seq_num: int) -> Task:
        """Robot ``robot`` served the open task ``seq_num``; its slot gets the next task.

        :raises TaskError: for a task that is not open, or not the robot's to serve.
        """
        task = next((t for t in self.open if t is not None and t.seq_num == seq_num), None)
        if task is None:
            raise TaskError(f"{agent_namespace(robot)} reports task {seq_num} served, but it is not open")
        if robot not in task.allowed:
            raise TaskError(f"{agent_namespace(robot)} reports task {seq_num} served, but may not serve it")
        self.served.append((robot, task))
        more = self.total is None or self.issued < self.total
        self.open[task.slot] = self._draw(task.slot) if more else None
        self.label += 1
        return task


@dataclass(frozen=True)
class TaskSpec:
    """A scenario's ``tasks:`` section: the table's draws (``seed``, ``bounds``, m on
    both axes: the world tasks appear in, ``share``), how many served tasks end the run
    (``serve``), and optionally the first tasks, one per robot (``positions``; who may
    serve each, ``allowed``, by default every robot)."""

    seed: int = 0
    bounds: tuple[float, float] = (-3.0, 3.0)
    share: float = 1.0
    serve: int = 12
    positions: tuple[tuple[float, float], ...] | None = None
    allowed: tuple[tuple[int, ...], ...] | None = None

    def validate(self, n: int) -> None:
        """:raises ScenarioError: naming the field, for a team of ``n``."""
        for name, least in (("seed", 0), ("serve", 1)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= least):
                raise ScenarioError(f"tasks.{name} must be a whole number >= {least}, got {value!r}")
        low, high = self.bounds
        if not (np.isfinite(low) and np.isfinite(high) and low < high):
            raise ScenarioError(f"tasks.bounds must be [low, high] with low < high, got {list(self.bounds)}")
        if not 0 <= self.share <= 1:
            raise ScenarioError(f"tasks.share must be a probability (0..1), got {self.share!r}")
        if self.positions is None:
            if self.allowed is not None:
                raise ScenarioError("tasks.allowed names who may serve the first tasks: give tasks.positions too")
            return
        if len(self.positions) != n:
            fewer = "fewer" if len(self.positions) < n else "more"
            raise ScenarioError(f"tasks.positions lists {len(self.positions)} tasks for {n} robots ({fewer} tasks "
                                "than robots): an assignment gives each robot one open task")  # fmt: skip
        for k, (x, y) in enumerate(self.positions):
            if not (low <= x <= high and low <= y <= high):
                raise ScenarioError(f"tasks.positions[{k}] = ({x:g}, {y:g}) is outside the world the tasks are in "
                                    f"(tasks.bounds: [{low:g}, {high:g}] on both axes)")  # fmt: skip
        allowed = self.first_allowed(n)
        if len(allowed) != n:
            given = len(allowed)
            raise ScenarioError(f"tasks.allowed must list who may serve each of the {n} first tasks, got {given}")
        for k, robots in enumerate(allowed):
            ids = all(isinstance(i, int) and not isinstance(i, bool) and 0 <= i < n for i in robots)
            if not robots or not ids:
                raise ScenarioError(f"tasks.allowed[{k}] must list robot ids in 0..{n - 1}, got {list(robots)}")
        from scipy.optimize import linear_sum_assignment  # here: every process reads scenarios, few give tasks

        possible = np.array([[0.0 if i in robots else 1.0 for robots in allowed] for i in range(n)])
        rows, cols = linear_sum_assignment(possible)
        stuck = sorted(int(k) for i, k in zip(rows, cols, strict=True) if possible[i, k])
        if stuck:
            raise ScenarioError(f"tasks.allowed: the first tasks cannot all be served at once by robots allowed to "
                                f"serve them (at most {n - len(stuck)} of {n}; see tasks {stuck})")  # fmt: skip

    def first_allowed(self, n: int) -> tuple[tuple[int, ...], ...]:
        return self.allowed if self.allowed is not None else tuple(tuple(range(n)) for _ in range(n))

    def table(self, n: int) -> TaskTable:
        """The table this section describes, for ``n`` robots."""
        first = None
        if self.positions is not None:
            first = [Task(k, k, tuple(map(float, p)), frozenset(a))
                     for k, (p, a) in enumerate(zip(self.positions, self.first_allowed(n), strict=True))]  # fmt: skip
        return TaskTable(n, seed=self.seed, bounds=self.bounds, share=self.share, first=first)

    def as_dict(self) -> dict[str, Any]:
        """The section as a scenario file holds it."""
        doc: dict[str, Any] = {"seed": self.seed, "bounds": list(self.bounds), "share": self.share, "serve": self.serve}
        if self.positions is not None:
            doc["positions"] = [list(p) for p in self.positions]
            doc["allowed"] = [list(a) for a in self.first_allowed(len(self.positions))]
        return doc


def task_spec(spec: Any) -> TaskSpec | None:
    """``tasks:`` of a scenario file (absent: None); checked against the team by :meth:`TaskSpec.validate`."""
    if spec is None:
        return None
    if not isinstance(spec, dict):
        raise ScenarioError(f"'tasks' must be a mapping, got {spec!r}")
    unknown = sorted(set(spec) - {"seed", "bounds", "share", "serve", "positions", "allowed"})
    if unknown:
        raise ScenarioError(
            f"tasks: unknown field(s) {unknown}; expected seed, bounds, share, serve, positions, allowed"
        )
    given = dict(spec)
    try:
        if "bounds" in given:
            low, high = map(float, given["bounds"])
            given["bounds"] = (low, high)
        if "share" in given:
            given["share"] = float(given["share"])
        if "positions" in given:
            given["positions"] = tuple((float(x), float(y)) for x, y in given["positions"])
        if "allowed" in given:
            given["allowed"] = tuple(tuple(robots) for robots in given["allowed"])
    except (TypeError, ValueError):
        raise ScenarioError("tasks: bounds must be [low, high], positions a list of [x, y], allowed a list of "
                            "lists of robot ids, share a number") from None  # fmt: skip
    return TaskSpec(**given)

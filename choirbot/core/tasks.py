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

import numpy as np

from choirbot.errors import ChoirbotError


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
    """

    def __init__(self, n: int, *, seed: int = 0, total: int | None = None,
                 bounds: tuple[float, float] = (-3.0, 3.0), share: float = 1.0) -> None:  # fmt: skip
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
        self.open: list[Task | None] = [self._draw(slot) for slot in range(n)]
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
            raise TaskError(f"agent_{robot} reports task {seq_num} served, but it is not open")
        if robot not in task.allowed:
            raise TaskError(f"agent_{robot} reports task {seq_num} served, but may not serve it")
        self.served.append((robot, task))
        more = self.total is None or self.issued < self.total
        self.open[task.slot] = self._draw(task.slot) if more else None
        self.label += 1
        return task

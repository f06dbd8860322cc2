"""Dynamic task assignment (ChoiRbot's task guidance and optimizer): every robot serves
one open task, the team's total distance least, found by the distributed simplex over
the neighbour exchange (:class:`choirbot.core.simplex.SimplexAgent`), and found again
each time a task is served and the table issues a new one (:mod:`choirbot.guidance.task_table`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from choirbot_interfaces.srv import PositionTaskService, TaskCompletionService

from choirbot.core.simplex import SimplexAgent, basis_problem
from choirbot.errors import ScenarioError
from choirbot.guidance.figures import TASKS
from choirbot.guidance.optimization import OptimizationGuidance
from choirbot.ros.figures import hand_over


class TaskAssignmentGuidance(OptimizationGuidance):
    """Solve ``s`` assigns the table's list ``s`` (its label): robot i's columns are the
    open tasks it may serve, each at the distance from where it stands as the solve
    begins. Once done, it drives to its task (a robot still driving keeps its task
    until then); there it reports the task served (``/task_completion``), holds, and
    asks for the solve of the list the table issues.

    Each round it sends its basis: ``2N - 1`` columns, each with its cost. The round a
    new list's solve begins at is the table's to say (the latest asked for so far), so
    that two tasks served at once begin the same solve whatever order their reports
    reach the table in."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._lists: dict[int, dict[int, tuple[int, np.ndarray]]] = {}  # label -> slot -> (seq_num, position)
        self._list_client = self.create_client(PositionTaskService, "/task_list")
        self._completion_client = self.create_client(TaskCompletionService, "/task_completion")
        self._simplex: SimplexAgent | None = None
        self._position: np.ndarray | None = None  # where the robot stood as the solve began
        self.task: tuple[int, int] | None = None  # (slot, seq_num) of the task it drives to
        if self.solves_at_start:
            self.solve_announced(self.solve)

    def message_shape(self) -> tuple[int, ...]:
        return (2 * self.n_agents - 1, 2)

    def message_problem(self, message: np.ndarray) -> str:
        return basis_problem(self.n_agents, message)

    def solve_announced(self, solve: int) -> None:
        request = PositionTaskService.Request(agent_id=self.agent_id, label=solve)
        self.call(f"task list {solve}", self._list_client, request, lambda r, s=solve: self._got_list(s, r),
                  repeatable=True)  # fmt: skip

    def _got_list(self, solve: int, response: PositionTaskService.Response) -> None:
        if response.tasks.label != solve:
            raise RuntimeError(f"the task table has no list {solve}")
        self._lists[solve] = {t.id: (t.seq_num, np.array(t.coordinates, dtype=float)) for t in response.tasks.tasks}

    def begin_solve(self) -> None:
        tasks = self._lists.get(self.begun)
        if tasks is None:
            raise RuntimeError(f"no task list {self.begun} from the task table")
        n, p = self.n_agents, self.current_pose.position[:2].copy()
        first = 2 * n - 1 + self.agent_id * n  # this robot's columns: first + slot
        own = {first + slot: float(np.linalg.norm(position - p)) for slot, (_, position) in tasks.items()}
        self._position, self._simplex = p, SimplexAgent(n, own, self.graph_diameter)

    def message(self) -> np.ndarray:
        return self._simplex.message()

    def update(self, received: list[np.ndarray]) -> bool:
        self._simplex.update(received)
        return self._simplex.done

    def finish(self) -> None:
        slot = self._simplex.task(self.agent_id)  # InfeasibleError: fails the solve
        seq_num, position = self._lists[self.begun][slot]
        self.task, self.goal = (slot, seq_num), position
        for old in [label for label in self._lists if label < self.begun]:
            del self._lists[old]

    def solve_record(self) -> dict:
        slot, seq_num = self.task
        cost = float(np.linalg.norm(self.goal - self._position))
        return {"position": self._position.tolist(), "slot": slot, "seq_num": seq_num, "cost": cost}

    def arrive(self) -> None:
        _, seq_num = self.task
        t = self.round_number / self.update_frequency
        request = TaskCompletionService.Request(agent_id=self.agent_id, task_seq_num=seq_num, start=self.next_start())
        self.call(f"served task {seq_num}", self._completion_client, request, lambda r: self._served(seq_num, t, r))

    def _served(self, seq_num: int, t: float, response: TaskCompletionService.Response) -> None:
        """The table's answer to task ``seq_num`` served at ``t``; the robot holds there
        until the next solve, unless one has given it another task meanwhile."""
        if self.task is not None and self.task[1] == seq_num:
            self.task = self.goal = None
        if not response.success:
            raise RuntimeError(f"the task table refused task {seq_num}: {response.message}")
        self.get_logger().info(f"served task {seq_num} at t = {t:.2f} s")
        hand_over(TASKS, {f"task {seq_num}": {"robot": self.agent_id, "t": t, "label": response.label}})
        self.request_solve(response.label, response.start)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        if scenario.tasks is None:
            raise ScenarioError(f"{scenario.guidance.cls} needs a task table: give the scenario a 'tasks' section")
        super().check_scenario(scenario)

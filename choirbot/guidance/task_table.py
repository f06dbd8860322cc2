"""The task table node (ChoiRbot's ``PositionTaskTable``): the open tasks of a dynamic
assignment, and the services the robots use, around :class:`choirbot.core.tasks.TaskTable`.

Services: ``/task_list`` (choirbot_interfaces/srv/PositionTaskService: the open tasks a
robot may serve, of the newest list or of the one its ``label`` names: the robots of
a solve all solve on the same list, however late they ask) and ``/task_completion``
(TaskCompletionService: a robot has served a task; the answer names the new list, and
the round its solve begins at: the latest any robot has asked for).
Publishes every open task on ``/task_table/tasks`` (PositionTaskArray, latched), for
whoever watches.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from choirbot_interfaces.msg import PositionTask, PositionTaskArray
from choirbot_interfaces.srv import PositionTaskService, TaskCompletionService
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSProfile

from choirbot.core.naming import agent_namespace
from choirbot.core.tasks import Task, TaskError, TaskTable
from choirbot.errors import ParameterError
from choirbot.guidance.figures import TASKS
from choirbot.ros.figures import hand_over
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare

TASKS_TOPIC = "/task_table/tasks"
LATCHED = QoSProfile(depth=1, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


class TaskTableNode(LeanNode):
    """ROS parameters: ``N`` (robots, and tasks open at a time), ``seed`` (0),
    ``bounds`` ([-3.0, 3.0]: where tasks appear, on both axes, m), ``share`` (1.0: the
    chance that a robot may serve a task; its slot's robot always may); optionally the
    first tasks, ``first_positions`` (x, y of each, in a row) and ``first_allowed``
    (row k: who may serve task k, N numbers 0 or 1; by default everyone)."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("task_table", **node_kwargs)
        n = declare(self, "N", Parameter.Type.INTEGER, "robots, and tasks open at a time")
        seed = declare(self, "seed", 0, "seed of the tasks' draws")
        bounds = declare(self, "bounds", [-3.0, 3.0], "where tasks appear, on both axes (m)")
        share = declare(self, "share", 1.0, "chance that a robot may serve a task")
        first = None
        if "first_positions" in self._parameter_overrides:  # the first tasks, given rather than drawn
            xy = declare(self, "first_positions", Parameter.Type.DOUBLE_ARRAY, "x, y of each first task (m)")
            mask = declare(self, "first_allowed", [1] * n * n, "who may serve each first task: N x N of 0 or 1")
            first = _first_tasks(n, xy, mask, self.get_fully_qualified_name())
        try:
            if len(bounds) != 2:
                raise ValueError(f"bounds must be (low, high), got {list(bounds)}")
            self.table = TaskTable(n, seed=seed, bounds=(bounds[0], bounds[1]), share=share, first=first)
        except ValueError as exc:
            raise ParameterError(f"{self.get_fully_qualified_name()}: {exc}") from None
        self.lists: dict[int, list[Task]] = {}
        self.start = 0  # the round the newest list's solve begins at
        self._publisher = self.create_publisher(PositionTaskArray, TASKS_TOPIC, LATCHED)
        self._issued()
        self.create_service(PositionTaskService, "/task_list", self._list)
        self.create_service(TaskCompletionService, "/task_completion", self._completion)
        self.get_logger().info(f"task table: {n} tasks open, in [{bounds[0]:g}, {bounds[1]:g}] m")

    def _issued(self) -> None:
        """A new list: kept by its label, handed over to the run, published."""
        label, tasks = self.table.label, [t for t in self.table.open if t is not None]
        self.lists[label] = tasks
        hand_over(TASKS, {f"label {label}": [task_record(t) for t in tasks]})
        self._publisher.publish(task_array(tasks, label, len(tasks)))

    def _list(self, request: PositionTaskService.Request, response: PositionTaskService.Response):
        label = request.label or self.table.label
        tasks = self.lists.get(label)
        if tasks is None:  # label 0 in the answer: no such list
            who = agent_namespace(request.agent_id)
            self.get_logger().error(f"{who} asked for list {label}, which was never issued")
            response.tasks = task_array([], 0, 0)
            return response
        mine = [t for t in tasks if request.agent_id in t.allowed]
        response.tasks = task_array(mine, label, len(tasks))
        return response

    def _completion(self, request: TaskCompletionService.Request, response: TaskCompletionService.Response):
        try:
            task = self.table.serve(request.agent_id, request.task_seq_num)
        except TaskError as exc:
            self.get_logger().error(str(exc))
            response.success, response.message, response.label = False, str(exc), self.table.label
            response.start = self.start
            return response
        self.get_logger().info(f"{agent_namespace(request.agent_id)} served task {task.seq_num}")
        self.start = max(self.start, request.start)  # a later list's solve never begins before an earlier one's
        self._issued()
        response.success, response.label, response.start = True, self.table.label, self.start
        return response


def _first_tasks(n: int, xy: list[float], mask: list[int], name: str) -> list[Task]:
    if len(xy) != 2 * n or len(mask) != n * n:
        raise ParameterError(f"{name}: parameters 'first_positions' and 'first_allowed' must hold 2 N = {2 * n} "
                             f"and N x N = {n * n} numbers, got {len(xy)} and {len(mask)}")  # fmt: skip
    if not set(mask) <= {0, 1}:
        raise ParameterError(f"{name}: parameter 'first_allowed' must hold only 0 and 1, got {sorted(set(mask))}")
    rows = np.reshape(mask, (n, n))
    return [Task(k, k, (float(xy[2 * k]), float(xy[2 * k + 1])), frozenset(np.flatnonzero(rows[k]).tolist()))
            for k in range(n)]  # fmt: skip


def task_record(task: Task) -> dict:
    """A task as the run's figures hold it."""
    return {"slot": task.slot, "seq_num": task.seq_num, "position": list(task.position),
            "allowed": sorted(task.allowed)}  # fmt: skip


def task_array(tasks: list[Task], label: int, count: int) -> PositionTaskArray:
    return PositionTaskArray(
        tasks=[PositionTask(coordinates=list(t.position), id=t.slot, seq_num=t.seq_num) for t in tasks],
        all_tasks_count=count,
        label=label,
    )


def main(args: list[str] | None = None) -> int:
    from choirbot.ros.spin import run_nodes

    return run_nodes([TaskTableNode], args)


if __name__ == "__main__":
    sys.exit(main())

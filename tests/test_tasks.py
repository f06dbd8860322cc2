"""The task table's state (choirbot.core.tasks): the same table whatever order the robots
report in, always assignable, and what it refuses."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from choirbot.core.tasks import TaskError, TaskTable


def assignable(table: TaskTable) -> bool:
    """Whether the open tasks have a perfect matching to robots allowed to serve them."""
    tasks = [t for t in table.open if t is not None]
    forbidden = np.array([[0.0 if i in t.allowed else 1.0 for t in tasks] for i in range(table.n)])
    rows, cols = linear_sum_assignment(forbidden)
    return forbidden[rows, cols].sum() == 0


def test_two_tasks_served_at_once_give_the_same_table_in_either_order():
    tables = [TaskTable(4, seed=3, share=0.5) for _ in range(2)]
    first = {t.slot: t for t in tables[0].open}
    a, b = first[0], first[2]
    tables[0].serve(0, a.seq_num)
    tables[0].serve(2, b.seq_num)
    tables[1].serve(2, b.seq_num)
    tables[1].serve(0, a.seq_num)
    assert tables[0].open == tables[1].open and tables[0].label == tables[1].label == 3
    assert {t.seq_num for t in tables[0].open} == {4, 1, 6, 3}  # slot + N * count


def test_every_table_can_be_assigned_and_tasks_stay_in_bounds():
    rng = np.random.default_rng(1)
    table = TaskTable(5, seed=7, share=0.3, total=40)
    while any(t is not None for t in table.open):
        assert assignable(table)
        task = table.open[rng.choice([k for k, t in enumerate(table.open) if t is not None])]
        assert all(-3.0 <= c <= 3.0 for c in task.position) and task.slot in task.allowed
        table.serve(min(task.allowed), task.seq_num)
    assert len(table.served) == 40 and table.issued == 40


def test_a_robot_may_report_only_an_open_task_of_its_own():
    table = TaskTable(3, seed=0, share=0.0)  # each task for its slot's robot alone
    task = table.open[1]
    with pytest.raises(TaskError, match=f"agent_0 reports task {task.seq_num} served, but may not serve it"):
        table.serve(0, task.seq_num)
    table.serve(1, task.seq_num)
    with pytest.raises(TaskError, match=f"agent_1 reports task {task.seq_num} served, but it is not open"):
        table.serve(1, task.seq_num)
    assert [t.seq_num for t in table.tasks_for(1)] == [1 + 3]
    with pytest.raises(ValueError, match="total"):
        TaskTable(3, total=2)

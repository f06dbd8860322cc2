"""The task table node's services over real DDS: each robot's list, kept by label, and
served tasks reported, refused when not open or not the robot's; what it publishes."""

from __future__ import annotations

from rclpy.parameter import Parameter

from choirbot.core.tasks import TaskTable
from tests.conftest import spin_until


def call(executor, client, request):
    spin_until(executor, client.service_is_ready, 10.0, f"{client.srv_name}")
    future = client.call_async(request)
    spin_until(executor, future.done, 10.0, f"an answer on {client.srv_name}")
    return future.result()


def test_lists_are_kept_by_label_and_served_tasks_renew_their_slot(context, executor):
    from choirbot_interfaces.msg import PositionTaskArray
    from choirbot_interfaces.srv import PositionTaskService, TaskCompletionService
    from rclpy.node import Node

    from choirbot.guidance.task_table import LATCHED, TASKS_TOPIC, TaskTableNode

    overrides = [Parameter("N", value=4), Parameter("seed", value=3), Parameter("share", value=0.5)]
    table = TaskTableNode(context=context, parameter_overrides=overrides)
    robot = Node("robot", context=context)
    executor.add_node(table)
    executor.add_node(robot)
    published: list[PositionTaskArray] = []
    robot.create_subscription(PositionTaskArray, TASKS_TOPIC, published.append, LATCHED)
    lists = robot.create_client(PositionTaskService, "/task_list")
    completion = robot.create_client(TaskCompletionService, "/task_completion")
    reference = TaskTable(4, seed=3, share=0.5)  # the same table, in the numpy core

    first = {i: call(executor, lists, PositionTaskService.Request(agent_id=i)).tasks for i in range(4)}
    for i, answer in first.items():
        assert answer.label == 1 and answer.all_tasks_count == 4
        assert [t.seq_num for t in answer.tasks] == [t.seq_num for t in reference.tasks_for(i)]
        assert [list(t.coordinates) for t in answer.tasks] == [list(t.position) for t in reference.tasks_for(i)]

    task = reference.tasks_for(2)[0]
    done = call(executor, completion, TaskCompletionService.Request(agent_id=2, task_seq_num=task.seq_num, start=9))
    assert (done.success, done.label, done.start) == (True, 2, 9)
    reference.serve(2, task.seq_num)
    newest = call(executor, lists, PositionTaskService.Request(agent_id=2)).tasks
    assert newest.label == 2 and [t.seq_num for t in newest.tasks] == [t.seq_num for t in reference.tasks_for(2)]
    # a robot late to the first solve still gets the first list
    late = call(executor, lists, PositionTaskService.Request(agent_id=2, label=1)).tasks
    assert (late.label, [t.seq_num for t in late.tasks]) == (1, [t.seq_num for t in first[2].tasks])
    assert call(executor, lists, PositionTaskService.Request(agent_id=2, label=9)).tasks.label == 0  # never issued

    again = call(executor, completion, TaskCompletionService.Request(agent_id=2, task_seq_num=task.seq_num))
    assert not again.success and "not open" in again.message and again.label == 2
    sooner = reference.tasks_for(0)[0]  # a report asking for a sooner start, taken after one asking for a later
    second = call(executor, completion, TaskCompletionService.Request(agent_id=0, task_seq_num=sooner.seq_num, start=8))
    assert (second.label, second.start) == (3, 9)  # never before the earlier list's
    reference.serve(0, sooner.seq_num)
    other = next(t for t in reference.open if 2 not in t.allowed)
    refused = call(executor, completion, TaskCompletionService.Request(agent_id=2, task_seq_num=other.seq_num))
    assert not refused.success and "may not serve it" in refused.message
    spin_until(executor, lambda: published and published[-1].label == 3, 10.0, "the latched list")
    assert len(published[-1].tasks) == 4
    table.destroy_node()
    robot.destroy_node()


def test_first_tasks_a_scenario_gives_reach_the_node_as_the_runner_passes_them(context, executor):
    from choirbot_interfaces.srv import PositionTaskService
    from rclpy.node import Node

    from choirbot.core.scenario import scenario_from_dict
    from choirbot.guidance.task_table import TaskTableNode
    from choirbot.runner.laws import resolve_law
    from choirbot.runner.parameters import node_parameters
    from tests.test_task_scenarios import FIRST, with_tasks

    scenario = scenario_from_dict(with_tasks(positions=FIRST, allowed=[[0, 1], [1], [2, 3], [3, 0]]))
    values = node_parameters(scenario, resolve_law(scenario))["/task_table"]
    table = TaskTableNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    robot = Node("robot", context=context)
    executor.add_node(table)
    executor.add_node(robot)
    lists = robot.create_client(PositionTaskService, "/task_list")
    for i in range(4):
        answer = call(executor, lists, PositionTaskService.Request(agent_id=i)).tasks
        expected = scenario.tasks.table(4).tasks_for(i)
        assert [(t.seq_num, tuple(t.coordinates)) for t in answer.tasks] == [(t.seq_num, t.position) for t in expected]
    table.destroy_node()
    robot.destroy_node()

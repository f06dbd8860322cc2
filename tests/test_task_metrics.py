"""The run's judge of a task assignment: a solve's cost beside the centralised optimum
(``scipy.optimize.linear_sum_assignment``), on what the processes hand over."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from choirbot.core.task_metrics import distance_driven, judge_solve, task_report


def tasks_at(points, allowed):
    return [{"slot": k, "seq_num": k, "position": list(p), "allowed": a} for k, (p, a) in
            enumerate(zip(points, allowed, strict=True))]  # fmt: skip


def brute_force(positions, tasks):
    n, best = len(positions), np.inf
    for perm in itertools.permutations(range(n)):
        if all(i in tasks[k]["allowed"] for i, k in enumerate(perm)):
            cost = sum(np.linalg.norm(np.array(tasks[k]["position"]) - positions[i]) for i, k in enumerate(perm))
            best = min(best, cost)
    return best


def test_the_optimum_and_a_worse_assignment_are_told_apart():
    rng = np.random.default_rng(0)
    for _ in range(20):
        positions = rng.uniform(-3, 3, (4, 2))
        allowed = [sorted({k} | {i for i in range(4) if rng.random() < 0.5}) for k in range(4)]
        tasks = tasks_at(rng.uniform(-3, 3, (4, 2)), allowed)
        best = brute_force(positions, tasks)
        verdicts = []
        for perm in itertools.permutations(range(4)):
            if all(i in tasks[k]["allowed"] for i, k in enumerate(perm)):
                verdict = judge_solve(positions, tasks, list(perm))
                assert verdict["valid"] and verdict["optimum"] == pytest.approx(best, rel=1e-12)
                verdicts.append((verdict["optimal"], verdict["cost"]))
        assert any(ok for ok, _ in verdicts)
        assert all(ok == (cost == pytest.approx(best, rel=1e-9)) for ok, cost in verdicts)


def test_a_task_taken_twice_or_not_allowed_is_not_an_assignment():
    tasks = tasks_at([[0, 0], [1, 0]], [[0, 1], [1]])
    assert not judge_solve(np.zeros((2, 2)), tasks, [0, 0])["valid"]  # task 0 twice
    assert not judge_solve(np.zeros((2, 2)), tasks, [1, 0])["valid"]  # robot 0 may not serve task 1
    assert judge_solve(np.zeros((2, 2)), tasks, [0, 1]) == {"cost": 1.0, "optimum": 1.0, "valid": True,
                                                             "optimal": True}  # fmt: skip


LOST = "no data from agent(s) [0] within 1 s"


def test_the_report_lists_every_solve_and_times_each_task_from_issue_to_assignment():
    tasks = {"label 1": tasks_at([[1, 0], [0, 1]], [[0, 1], [0, 1]]),
             "label 2": tasks_at([[3, 0], [0, 1]], [[0, 1], [0, 1]]),
             "label 3": tasks_at([[3, 0], [0, 2]], [[0, 1], [0, 1]]),
             "task 0": {"robot": 0, "t": 2.0, "label": 2}, "task 1": {"robot": 1, "t": 2.5, "label": 3}}  # fmt: skip
    tasks["label 2"][0]["seq_num"] = 2  # slot 0's second task
    tasks["label 3"][0]["seq_num"], tasks["label 3"][1]["seq_num"] = 2, 3

    def part(solve, rounds, wall, position, slot, seq_num, t):
        return {"solve": solve, "rounds": rounds, "wall_s": wall, "position": position, "slot": slot,
                "seq_num": seq_num, "t": t}  # fmt: skip

    solves = {"agent_0 solve 1": part(1, 4, 0.1, [0, 0], 0, 0, 0.0),
              "agent_1 solve 1": part(1, 5, 0.2, [0, 0], 1, 1, 0.0),
              "agent_0 solve 2": part(2, 3, 0.1, [1, 0], 0, 2, 2.5),
              "agent_1 solve 3": {"solve": 3, "failed": LOST, "rounds": 2, "t": 3.0}}  # fmt: skip
    report = task_report(solves, tasks, 2, 10.0)
    first, second, third = report["solves"]
    assert (first["optimal"], first["cost"], first["rounds"], first["assignment"]) == (True, 2.0, 5, [0, 1])
    assert first["wall_s"] == 0.2  # the last robot's
    assert "superseded" in second and third["failed"] == {"agent_1": LOST} and third["acted_on_by"] == []
    assert report["tasks_served"] == 2 and report["all_optimal"]
    assert report["time_to_assignment_s"] == {"mean": 0.5, "max": 0.5}  # both issued at 0, assigned at 0.5
    assert task_report(solves, tasks, 2, 10.0, until_s=2.2)["tasks_served"] == 1


def test_distance_driven_is_each_robots_path_length():
    xy = np.array([[[0, 0], [1, 1]], [[3, 4], [1, 1]], [[3, 0], [1, 2]]], dtype=float)
    assert distance_driven(xy) == [9.0, 1.0]

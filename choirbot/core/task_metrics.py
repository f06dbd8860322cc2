"""How a dynamic task assignment went, judged by a centralised solver: every solve the
team finished, its assignment and cost beside ``scipy.optimize.linear_sum_assignment``'s
optimum of the same costs, and the tasks served (plain numpy and scipy, no rclpy).

Made of what the run's processes handed over (:mod:`choirbot.ros.figures`): each
agent's part in each solve (``SOLVES``: where it stood, the task it took, the rounds),
and the table's lists and the tasks served (``TASKS``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from choirbot.core.naming import agent_index, agent_namespace

#: Relative difference within which the team's cost is the optimum.
OPTIMUM_RTOL = 1e-9
#: The cost of a pairing that is not allowed, for the centralised solver.
FORBIDDEN = 1e9


def judge_solve(positions: np.ndarray, tasks: list[dict], slots: list[int]) -> dict[str, Any]:
    """One solve: robot i stood at ``positions[i]`` and took the task of slot
    ``slots[i]`` of ``tasks`` (the list's records: slot, seq_num, position, allowed).
    Its cost, the centralised optimum, and whether it is a valid assignment at that cost."""
    n = len(positions)
    by_slot = {t["slot"]: t for t in tasks}
    costs = np.full((n, n), FORBIDDEN)
    for slot, task in by_slot.items():
        for i in task["allowed"]:
            costs[i, slot] = float(np.linalg.norm(np.asarray(task["position"]) - positions[i]))
    from scipy.optimize import linear_sum_assignment  # here: every run's report imports this module, few judge tasks

    rows, cols = linear_sum_assignment(costs)
    optimum = float(costs[rows, cols].sum())
    valid = sorted(slots) == sorted(by_slot) and all(i in by_slot[s]["allowed"] for i, s in enumerate(slots))
    cost = float(sum(costs[i, s] for i, s in enumerate(slots))) if valid else None
    optimal = valid and optimum < FORBIDDEN and abs(cost - optimum) <= OPTIMUM_RTOL * max(1.0, optimum)
    return {"cost": cost, "optimum": optimum, "valid": valid, "optimal": bool(optimal)}


def task_report(solves: dict[str, dict], tasks: dict[str, Any], n: int, rate_hz: float,
                until_s: float | None = None) -> dict[str, Any]:  # fmt: skip
    """The run's tasks: every solve (when it began, where the robots stood, the tasks,
    the assignment, its cost and the optimum, the rounds it took; a solve a newer one
    replaced before every robot finished it, and one that failed, say so), the tasks
    served (up to ``until_s``, the run's end), and how long each served task waited from
    its issue to its assignment."""
    by_solve = _by_solve(solves, until_s)
    everything = served_tasks(tasks)
    served = [s for s in everything if until_s is None or s[0] <= until_s + 1e-9]
    report: list[dict] = []
    assigned_at: dict[int, float] = {}  # seq_num -> when a finished solve first gave it to a robot
    labels = {1} | {tasks[f"task {q}"]["label"] for _, q, _ in served}  # the first list, and those served ones made
    for solve in sorted(labels | set(by_solve)):
        parts = by_solve.get(solve, {})
        entry: dict[str, Any] = {"solve": solve}
        failed = {r: p["failed"] for r, p in parts.items() if "failed" in p}
        if failed:
            entry["failed"] = {agent_namespace(r): why for r, why in sorted(failed.items())}
            entry["acted_on_by"] = [agent_namespace(r) for r in sorted(parts) if r not in failed]  # on what they had
        elif not parts and solve > max(by_solve, default=0):
            entry["unfinished"] = "the run ended first"
        elif len(parts) < n:
            entry["superseded"] = f"{len(parts)} of {n} robots acted on it before they heard of a newer solve"
        else:
            ordered = [parts[i] for i in range(n)]
            list_tasks = tasks.get(f"label {solve}", [])
            positions = np.array([p["position"] for p in ordered])
            slots = [p["slot"] for p in ordered]
            begun = ordered[0]["t"]
            rounds = max(p["rounds"] for p in ordered)
            entry["wall_s"] = max(p["wall_s"] for p in ordered)  # from its first round to the last robot's done
            judged = judge_solve(positions, list_tasks, slots)
            entry.update(t=begun, rounds=rounds, positions=positions.tolist(), tasks=list_tasks,
                         assignment=[p["seq_num"] for p in ordered], **judged)  # fmt: skip
            for p in ordered:
                assigned_at.setdefault(p["seq_num"], begun + rounds / rate_hz)
        report.append(entry)
    issued_at, where = _issue_times(tasks, everything, n), _task_positions(tasks)
    waits = [assigned_at[q] - issued_at[q] for _, q, _ in served if q in assigned_at and q in issued_at]
    judged = [e for e in report if "optimal" in e]
    issued = [{"seq_num": q, "t": t, "position": where[q]} for q, t in sorted(issued_at.items())
              if until_s is None or t <= until_s + 1e-9]  # fmt: skip
    return {
        "tasks_served": len(served),
        "issued": issued,
        "served": [{"t": t, "seq_num": q, "robot": r} for t, q, r in served],
        "solves": report,
        "solves_finished": len(judged),
        "all_optimal": bool(judged) and all(e["optimal"] for e in judged),
        "rounds_max": max((e["rounds"] for e in judged), default=None),
        "time_to_assignment_s": _spread(waits),
    }


def served_tasks(tasks: dict[str, Any]) -> list[tuple[float, int, int]]:
    """The tasks served, as the robots handed them over (keyed "task q"): (sim time,
    seq_num, robot) each, in the order served."""
    return sorted((v["t"], int(k.split()[1]), v["robot"]) for k, v in tasks.items() if k.startswith("task "))


def solve_report(solves: dict[str, dict], until_s: float | None = None) -> list[dict[str, Any]]:
    """Any optimisation law's solves (begun by ``until_s``): per solve, the rounds each
    robot took, and why it failed at any that failed."""
    report = []
    for solve, parts in sorted(_by_solve(solves, until_s).items()):
        rounds = {agent_namespace(r): p["rounds"] for r, p in sorted(parts.items())}
        entry: dict[str, Any] = {"solve": solve, "rounds": rounds}
        failed = {agent_namespace(r): p["failed"] for r, p in sorted(parts.items()) if "failed" in p}
        report.append({**entry, "failed": failed} if failed else entry)
    return report


def _by_solve(solves: dict[str, dict], until_s: float | None) -> dict[int, dict[int, dict]]:
    """The agents' records (keyed "agent_i solve s") by solve and robot, of the solves
    begun by ``until_s``."""
    by_solve: dict[int, dict[int, dict]] = {}
    for key, record in solves.items():
        if until_s is None or record["t"] <= until_s + 1e-9:
            robot = agent_index(key.split()[0])
            by_solve.setdefault(record["solve"], {})[robot] = record
    return by_solve


def _issue_times(tasks: dict[str, Any], served: list[tuple[float, int, int]], n: int) -> dict[int, float]:
    """When each task was issued: when the task before it in its slot (``seq_num - n``)
    was served (the first ``n`` at 0)."""
    serve_time = {q: t for t, q, _ in served}
    issued: dict[int, float] = {}
    for key in sorted((k for k in tasks if k.startswith("label ")), key=lambda k: int(k.split()[1])):
        for task in tasks[key]:
            q = task["seq_num"]
            if q < n:
                issued[q] = 0.0
            elif q not in issued and q - n in serve_time:
                issued[q] = serve_time[q - n]
    return issued


def _task_positions(tasks: dict[str, Any]) -> dict[int, list[float]]:
    return {t["seq_num"]: t["position"] for key, value in tasks.items() if key.startswith("label ") for t in value}


@dataclass(frozen=True)
class TaskMark:
    """A task as the plots and the video draw it: where, when it was issued, and when
    and by which robot it was served (None: still open at the run's end)."""

    seq_num: int
    position: tuple[float, float]
    issued_s: float
    served_s: float | None = None
    robot: int | None = None


def task_marks(report: dict[str, Any]) -> list[TaskMark]:
    """The tasks of a :func:`task_report` (``metrics.json``'s ``tasks``)."""
    served = {s["seq_num"]: s for s in report["served"]}
    marks = []
    for task in report["issued"]:
        by = served.get(task["seq_num"])
        marks.append(TaskMark(task["seq_num"], tuple(task["position"]), task["t"],
                              None if by is None else by["t"], None if by is None else by["robot"]))  # fmt: skip
    return marks


def _spread(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {"mean": round(float(np.mean(values)), 3), "max": round(float(np.max(values)), 3)}


def distance_driven(xy: np.ndarray) -> list[float]:
    """Per robot, the length of its path (m), from samples ``xy`` (samples, robots, 2)."""
    if len(xy) < 2:
        return [0.0] * xy.shape[1]
    return np.linalg.norm(np.diff(xy, axis=0), axis=2).sum(axis=0).round(3).tolist()

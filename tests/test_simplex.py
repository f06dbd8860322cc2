"""The distributed simplex (Bürger, Notarstefano, Bullo and Allgöwer, 2012) for the
multi-robot assignment, judged by an independent solver: every agent ends with the
same basis, the centralised lexicographic optimum, whose assignment costs what
``scipy.optimize.linear_sum_assignment`` finds, on random, tied and degenerate costs
and on graphs of every diameter."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from choirbot.core import graphs
from choirbot.core.simplex import (
    InfeasibleError,
    SimplexAgent,
    assignment,
    assignment_program,
    basis_problem,
    distributed_simplex,
    lex_optimal_basis,
    robot_columns,
)


def costs_of(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    if kind == "uniform":
        return np.linalg.norm(rng.uniform(-3, 3, (n, 1, 2)) - rng.uniform(-3, 3, (1, n, 2)), axis=2)  # distances
    if kind == "ties":
        return rng.integers(0, 3, (n, n)).astype(float)
    return np.ones((n, n))  # every assignment optimal: the most degenerate


def solve(costs: np.ndarray, adjacency: np.ndarray, allowed: np.ndarray | None = None):
    n = len(costs)
    program = assignment_program(costs)
    held = [robot_columns(n, i, allowed) for i in range(n)]
    in_neighbors = [graphs.neighbors(adjacency, i)[0] for i in range(n)]
    bases, rounds = distributed_simplex(program, held, in_neighbors, graphs.diameter(adjacency))
    return program, held, bases, rounds


@pytest.mark.parametrize("kind", ["uniform", "ties", "degenerate"])
@pytest.mark.parametrize("graph", ["ring", "path", "random"])
def test_every_agent_ends_with_the_optimal_assignment(kind, graph):
    rng = np.random.default_rng(["uniform", "ties", "degenerate"].index(kind))
    for n in range(2, 9):
        adjacency = {"ring": graphs.ring(n), "random": graphs.random_connected(n, 0.3, n)}.get(graph)
        if graph == "path":
            adjacency = graphs._from_edges(n, [(i, i + 1) for i in range(n - 1)])
        costs = costs_of(kind, n, rng)
        program, held, bases, _ = solve(costs, adjacency)
        assert all(b == bases[0] for b in bases), (n, bases)
        central = lex_optimal_basis(program, [c for h in held for c in h], list(range(program.m)))
        assert bases[0] == central  # the same unique basis, found over the graph
        team = assignment(program, bases[0], n)
        assert sorted(team) == list(range(n)) and sorted(team.values()) == list(range(n))  # a permutation
        rows, cols = linear_sum_assignment(costs)
        optimum = costs[rows, cols].sum()
        assert sum(costs[i, k] for i, k in team.items()) == pytest.approx(optimum, rel=1e-9, abs=1e-12)


def test_the_basis_is_the_same_from_any_start():
    rng = np.random.default_rng(5)
    costs = costs_of("ties", 5, rng)
    program = assignment_program(costs)
    everything = [c for i in range(5) for c in robot_columns(5, i)]
    from_artificial = lex_optimal_basis(program, everything, list(range(program.m)))
    half = lex_optimal_basis(program, everything[: len(everything) // 2], list(range(program.m)))
    assert lex_optimal_basis(program, everything, half) == from_artificial


def test_an_infeasible_basis_is_the_same_from_any_start_too():
    costs = np.arange(9.0).reshape(3, 3)
    allowed = np.ones((3, 3), dtype=bool)
    allowed[:, 2] = False  # nobody may serve task 2
    program = assignment_program(costs)
    everything = [c for i in range(3) for c in robot_columns(3, i, allowed)]
    bases = {tuple(lex_optimal_basis(program, everything, start)) for start in
             (list(range(program.m)), lex_optimal_basis(program, everything[:3], list(range(program.m))))}  # fmt: skip
    assert len(bases) == 1


def test_robots_that_may_serve_only_some_tasks_are_assigned_among_them_or_refused():
    costs = np.array([[1.0, 2.0, 3.0], [2.0, 1.0, 9.0], [5.0, 4.0, 1.0]])
    allowed = np.array([[True, True, False], [True, True, True], [False, True, True]])
    program, _, bases, _ = solve(costs, graphs.ring(3), allowed)
    team = assignment(program, bases[0], 3)
    penalised = np.where(allowed, costs, 1e6)
    rows, cols = linear_sum_assignment(penalised)
    assert team == dict(zip(rows.tolist(), cols.tolist(), strict=True))
    nobody = allowed.copy()
    nobody[:, 2] = False  # no robot may serve task 2
    program, _, bases, _ = solve(costs, graphs.ring(3), nobody)
    with pytest.raises(InfeasibleError, match="no assignment serves every robot and task"):
        assignment(program, bases[0], 3)


def test_the_diameter_counts_the_hops_a_message_needs():
    assert graphs.diameter(graphs.ring(6)) == 3
    assert graphs.diameter(graphs.complete(4)) == 1
    assert graphs.diameter(graphs._from_edges(5, [(i, i + 1) for i in range(4)])) == 4
    with pytest.raises(ValueError, match="reaches no path"):
        graphs.diameter(np.zeros((3, 3), dtype=int))


def test_a_malformed_basis_is_named_and_an_agents_own_costs_stay_its_own():
    n = 3
    agent = SimplexAgent(n, {5 + k: float(k + 1) for k in range(n)}, diameter=1)  # robot 0: columns 5, 6, 7
    good = agent.message()
    assert good.shape == (5, 2) and basis_problem(n, good) == ""
    assert "shape" in basis_problem(n, good[:4])
    assert "whole numbers" in basis_problem(n, good + np.array([[0.5, 0]]))
    assert "whole numbers" in basis_problem(n, np.vstack([good[:4], [[99, 0]]]))
    assert "twice" in basis_problem(n, np.vstack([good[:4], good[:1]]))
    assert "negative" in basis_problem(n, good * [1, -1] - [0, 1])
    assert "artificial column's cost must be 0" in basis_problem(n, good + np.array([[0, 1.0]] + [[0, 0]] * 4))
    liar = good.copy()
    liar[:, 1] = 0.0  # a neighbour claiming this agent's columns cost nothing
    agent.update([liar])
    assert agent.program().costs[5:8].tolist() == [1.0, 2.0, 3.0]

"""The distributed simplex of Bürger, Notarstefano, Bullo and Allgöwer (2012), for the
multi-robot assignment, in plain numpy (no rclpy).

A linear program ``min c^T x, A x = b, x >= 0`` whose columns are spread over agents:
each agent holds its own columns (a robot's: one per task it may serve) and a basis
(``m`` columns), and in every round takes its in-neighbours' bases, solves the program
restricted to its own columns, its basis and theirs, and keeps the optimal basis. The
basis is the *lexicographically* optimal one (costs perturbed by the columns' order,
the right-hand side by the rows'), which is unique for a set of columns: so the
agents' bases only get better, and once every column of the optimum has travelled
the graph they are one and the same basis, degenerate programs and ties included. An
agent stops once its basis has not changed for ``2 * diameter + 1`` rounds (the
paper's rule: by then every agent has it).

Infeasibility is exact too: artificial columns (one per row) start every basis, and
their cost comes first in the lexicographic order (big-M without a number M): a
solution that still uses one is an assignment that cannot be made.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from choirbot.errors import ChoirbotError

#: Numbers this close to zero are zero (costs are distances in metres).
TOL = 1e-9


class InfeasibleError(ChoirbotError):
    """Raised when no assignment serves every robot and every task."""


@dataclass(frozen=True)
class Program:
    """``min c^T x, A x = b, x >= 0`` over columns identified by their index: ``costs``
    (n,), ``matrix`` (m, n) of full row rank with the artificial columns, ``rhs`` (m,)
    with ``rhs >= 0``. Columns ``0 .. m-1`` are the artificial ones (the identity)."""

    costs: np.ndarray
    matrix: np.ndarray
    rhs: np.ndarray

    @property
    def m(self) -> int:
        return self.matrix.shape[0]

    def lex_cost(self, columns: Sequence[int]) -> np.ndarray:
        """Each column's cost as a lexicographic vector (len(columns), 2 + n): whether it
        is artificial, its cost, then its place in the columns' order (the perturbation)."""
        columns = np.asarray(columns)
        out = np.zeros((len(columns), 2 + len(self.costs)))
        out[:, 0] = columns < self.m
        out[:, 1] = self.costs[columns]
        out[np.arange(len(columns)), 2 + columns] = 1.0
        return out


def assignment_program(costs: np.ndarray) -> Program:
    """The assignment of N robots to N tasks with ``costs`` (N, N), robot i to task k at
    ``costs[i, k]``. Rows: one per robot, one per task but the last (every constraint
    summed gives it); columns: the artificial ones, then ``(i, k)`` at ``m + i * N + k``.
    Who may serve what decides which columns the robots hold (:func:`robot_columns`)."""
    costs = np.asarray(costs, dtype=float)
    n = costs.shape[0]
    if costs.shape != (n, n) or n < 1 or not np.all(np.isfinite(costs)):
        raise ValueError(f"costs must be a square matrix of finite numbers, got shape {costs.shape}")
    return Program(np.concatenate([np.zeros(2 * n - 1), costs.ravel()]), *_assignment_rows(n))


def _assignment_rows(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The constraints of an assignment of ``n``: the matrix (artificial columns first) and
    the right-hand side."""
    m = 2 * n - 1
    real = np.zeros((m, n * n))
    for i in range(n):
        for k in range(n):
            real[i, i * n + k] = 1.0
            if k < n - 1:
                real[n + k, i * n + k] = 1.0
    return np.hstack([np.eye(m), real]), np.ones(m)


def robot_columns(n: int, robot: int, allowed: np.ndarray | None = None) -> list[int]:
    """The columns robot ``robot`` holds: one per task it may serve."""
    m = 2 * n - 1
    return [m + robot * n + k for k in range(n) if allowed is None or allowed[robot, k]]


def lex_optimal_basis(program: Program, columns: Sequence[int], basis: Sequence[int]) -> list[int]:
    """The lexicographically optimal basis of ``program`` restricted to ``columns`` and
    the artificial ones, from ``basis`` (a feasible basis), by the primal simplex with
    the lexicographic rules: no cycling, and the same basis whatever the start."""
    columns = sorted(set(columns) | set(basis) | set(range(program.m)))  # the artificial ones always: unique
    basis = list(basis)
    a, rhs = program.matrix, program.rhs
    lex = {j: row for j, row in zip(columns, program.lex_cost(columns), strict=True)}
    for _ in range(50 * len(columns) + 50):
        inverse = np.linalg.inv(a[:, basis])
        duals = np.array([lex[j] for j in basis]).T @ inverse  # (2 + n, m)
        entering, best = None, None
        for j in columns:
            if j in basis:
                continue
            reduced = lex[j] - duals @ a[:, j]
            if _lex_negative(reduced) and (best is None or _lex_less(reduced, best)):
                entering, best = j, reduced
        if entering is None:
            return sorted(basis)
        direction = inverse @ a[:, entering]
        rows = np.flatnonzero(direction > TOL)
        if not len(rows):
            raise ValueError("unbounded: not an assignment program")
        table = np.column_stack([inverse @ rhs, inverse])  # the perturbed right-hand side
        leave = rows[0]
        for r in rows[1:]:
            if _lex_less(table[r] / direction[r], table[leave] / direction[leave]):
                leave = r
        basis[leave] = entering
    raise RuntimeError("the simplex did not finish: lexicographic pivoting should not cycle")


def _lex_negative(v: np.ndarray) -> bool:
    nonzero = np.flatnonzero(np.abs(v) > TOL)
    return bool(len(nonzero)) and v[nonzero[0]] < 0


def _lex_less(u: np.ndarray, v: np.ndarray) -> bool:
    return _lex_negative(u - v)


def solution(program: Program, basis: Sequence[int]) -> dict[int, float]:
    """The basic solution's nonzero values by column (the artificial ones included)."""
    values = np.linalg.solve(program.matrix[:, list(basis)], program.rhs)
    return {j: float(v) for j, v in zip(basis, values, strict=True) if v > TOL}


def assignment(program: Program, basis: Sequence[int], n: int) -> dict[int, int]:
    """Robot -> task of an assignment basis.

    :raises InfeasibleError: when the basis still needs an artificial column.
    """
    values = solution(program, basis)
    artificial = [j for j in values if j < program.m]
    if artificial:
        raise InfeasibleError(f"no assignment serves every robot and task ({len(artificial)} left unmatched)")
    m = program.m
    return {(j - m) // n: (j - m) % n for j, v in values.items() if v > 0.5}


def basis_problem(n: int, message: np.ndarray) -> str:
    """What is wrong with a basis sent in an assignment of ``n`` (a
    :meth:`SimplexAgent.message`), in words ("" when nothing is)."""
    m = 2 * n - 1
    if message.shape != (m, 2):
        return f"a basis must be {m} columns and their costs, got shape {message.shape}"
    columns, last = message[:, 0], m + n * n - 1
    if not np.array_equal(columns, np.round(columns)) or columns.min() < 0 or columns.max() > last:
        return f"a basis's columns must be whole numbers in 0..{last}"
    if len(set(columns.tolist())) != m:
        return "a basis lists a column twice"
    if (message[:, 1] < 0).any():
        return "a basis's costs must not be negative"
    if (message[columns < m, 1] != 0).any():
        return "an artificial column's cost must be 0"
    return ""


class SimplexAgent:
    """One agent's side of the distributed simplex: its own columns (with their costs,
    which only it knows), the costs its neighbours' bases told it, and its basis.

    A round: :meth:`message` goes to the out-neighbours (the basis, each column with its
    cost: ``(m, 2)``), :meth:`update` takes the in-neighbours' and keeps the optimal
    basis; :attr:`done` once it has not changed for ``2 * diameter + 1`` rounds.

    :param n: robots (and tasks) of the assignment.
    :param own: this agent's columns and their costs, ``{column: cost}``.
    """

    def __init__(self, n: int, own: dict[int, float], diameter: int) -> None:
        self.n, self.m, self.diameter = n, 2 * n - 1, diameter
        self.own = sorted(own)
        self._costs = np.zeros(self.m + n * n)
        for column, cost in own.items():
            self._costs[column] = cost
        self._rows = _assignment_rows(n)
        self.basis = list(range(self.m))
        self.basis = self._optimal(self.own)
        self.unchanged = 0

    @property
    def done(self) -> bool:
        return self.unchanged >= 2 * self.diameter + 1

    def message(self) -> np.ndarray:
        """The basis, a column and its cost a row."""
        return np.column_stack([self.basis, self._costs[self.basis]]).astype(float)

    def update(self, received: Sequence[np.ndarray]) -> None:
        """One round on the in-neighbours' messages."""
        heard = []
        for message in received:
            columns = message[:, 0].astype(int)
            theirs = ~np.isin(columns, self.own)  # an agent's own costs are its own to say
            self._costs[columns[theirs]] = message[theirs, 1]
            heard.extend(columns.tolist())
        new = self._optimal([*self.own, *self.basis, *heard])
        self.basis, self.unchanged = new, 0 if new != self.basis else self.unchanged + 1

    def program(self) -> Program:
        """The assignment program as far as this agent knows its costs."""
        return Program(self._costs, *self._rows)

    def task(self, robot: int) -> int:
        """The task the basis gives ``robot``.

        :raises InfeasibleError: when the basis still needs an artificial column.
        """
        return assignment(self.program(), self.basis, self.n)[robot]

    def _optimal(self, columns: Sequence[int]) -> list[int]:
        return lex_optimal_basis(self.program(), columns, self.basis)


def distributed_simplex(program: Program, held: Sequence[Sequence[int]], in_neighbors: Sequence[Sequence[int]],
                        diameter: int, max_rounds: int = 1000) -> tuple[list[list[int]], int]:  # fmt: skip
    """Every agent's basis once each has stopped (unchanged for ``2 * diameter + 1``
    rounds), and the rounds it took, in synchronous rounds: round r uses the bases the
    in-neighbours had after round r - 1. ``held[i]``: agent i's own columns. The
    agents are :class:`SimplexAgent`, as each robot's guidance runs one."""
    n = round((program.m + 1) / 2)
    agents = [SimplexAgent(n, {c: float(program.costs[c]) for c in own}, diameter) for own in held]
    for rounds in range(1, max_rounds + 1):
        sent = [agent.message() for agent in agents]
        for i, agent in enumerate(agents):
            agent.update([sent[j] for j in in_neighbors[i]])
        if all(agent.done for agent in agents):
            return [agent.basis for agent in agents], rounds
    raise RuntimeError(f"the distributed simplex did not stop within {max_rounds} rounds")

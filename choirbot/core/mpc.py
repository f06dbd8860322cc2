"""Distributed model predictive control (Richards and How, 2007), as ChoiRbot's MPC
example, and the centralised MPC of the same problem, in plain numpy with Clarabel (no
rclpy).

N integrators ``x_i+ = x_i + Ts u_i`` (d coordinates each) regulated to the origin,
with ``|x_i| <= x_max`` and ``|u_i| <= u_max`` (each coordinate) and every pair kept
within ``coupling`` of each other (``|x_i - x_j| <= coupling``, each coordinate: the
rows of ChoiRbot's C matrix). Each step, the agents update in label order: agent i
solves its own QP over the horizon, ``min sum_t x_t' Q x_t + u_t' R u_t``, keeping the
coupling with the others' latest plans (those updated this step, and the others' plans
of the step before, shifted by one and continued by the LQR terminal controller), and
applies its first input. The centralised MPC solves one QP over every agent at once.

Every QP is solved by Clarabel, an interior-point solver. On this example's QPs
(``scripts/bench_mpc.py``) its worst constraint violation is 1e-10, against OSQP's
3e-3 at OSQP's default tolerances; OSQP matches Clarabel only at 1e-8 and polished,
and is then 4 times slower (0.43 ms a QP against 1.8 ms).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
from scipy.linalg import solve_discrete_are

from choirbot.errors import ChoirbotError


class InfeasibleMpcError(ChoirbotError):
    """Raised when an MPC step's QP has no solution: the start breaks a constraint, or
    the others' plans leave this agent no way to keep them."""


@dataclass(frozen=True)
class Qp:
    """``min z' P z / 2`` with ``A z = b`` in its first ``equalities`` rows and
    ``A z <= b`` in the rest."""

    p: sp.csc_matrix
    a: sp.csc_matrix
    b: np.ndarray
    equalities: int

    def solve(self) -> np.ndarray:
        """The minimiser, by Clarabel.

        :raises InfeasibleMpcError: when it has none.
        """
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        cones = [clarabel.ZeroConeT(self.equalities), clarabel.NonnegativeConeT(len(self.b) - self.equalities)]
        solution = clarabel.DefaultSolver(self.p, np.zeros(self.p.shape[0]), self.a, self.b, cones, settings).solve()
        if str(solution.status) not in ("Solved", "AlmostSolved"):
            raise InfeasibleMpcError(f"the MPC's QP is {solution.status}: no plan keeps every constraint")
        return np.asarray(solution.x)


def _weight(name: str, value: Any) -> np.ndarray:
    """A weight matrix, square, symmetric and positive definite.

    :raises ValueError: naming it, for one that is not.
    """
    m = np.atleast_2d(np.asarray(value, dtype=float))
    if m.ndim != 2 or m.shape[0] != m.shape[1]:
        raise ValueError(f"{name} must be a square matrix, got shape {m.shape}")
    if not np.all(np.isfinite(m)) or not np.allclose(m, m.T):
        raise ValueError(f"{name} must be symmetric and finite, got {m.tolist()}")
    lowest = float(np.linalg.eigvalsh(m).min())
    if lowest <= 0:
        raise ValueError(f"{name} must be positive definite, but its least eigenvalue is {lowest:g}")
    return m


@dataclass(frozen=True, eq=False)
class Mpc:
    """The problem: ``horizon`` steps of ``ts`` s, the bounds, the coupling distance,
    and the weights ``q`` and ``r`` (d x d, symmetric positive definite; d, the
    coordinates of each agent's state, is theirs: ChoiRbot's example has Q = R = I, d = 1).

    :raises ValueError: naming what is wrong with any of them.
    """

    horizon: int = 10
    ts: float = 1.0
    x_max: float = 10.0
    u_max: float = 0.5
    coupling: float = 2.0
    q: np.ndarray = field(default_factory=lambda: np.eye(1))
    r: np.ndarray = field(default_factory=lambda: np.eye(1))

    def __post_init__(self) -> None:
        for name in ("ts", "x_max", "u_max", "coupling"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.horizon < 1:
            raise ValueError(f"the horizon must be at least 1 step, got {self.horizon}")
        q, r = _weight("Q", self.q), _weight("R", self.r)
        if q.shape != r.shape:
            raise ValueError(f"Q is {q.shape[0]} x {q.shape[0]} but R is {r.shape[0]} x {r.shape[0]}: they must be "
                             "the same size, a row per coordinate of the state (and of the input)")  # fmt: skip
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "r", r)

    @property
    def d(self) -> int:
        """The coordinates of each agent's state (and input)."""
        return self.q.shape[0]

    @cached_property
    def lqr_gain(self) -> np.ndarray:
        """The terminal controller ``u = K x`` (d x d) of the plans' continuation: the
        infinite-horizon LQR of ``x+ = x + ts u`` (ChoiRbot's, in closed form for
        Q = R = I, is its d = 1 case)."""
        a, b = np.eye(self.d), self.ts * np.eye(self.d)
        p = solve_discrete_are(a, b, self.q, self.r)
        return -np.linalg.solve(self.r + b.T @ p @ b, b.T @ p @ a)

    def check_start(self, x0: np.ndarray) -> None:
        """:raises InfeasibleMpcError: naming the agent and the constraint a start breaks."""
        for i, x in enumerate(x0):
            if np.any(np.abs(x) > self.x_max):
                raise InfeasibleMpcError(
                    f"agent {i} starts at {np.round(x, 4).tolist()}, outside |x| <= {self.x_max:g}"
                )
        for i in range(len(x0)):
            for j in range(i + 1, len(x0)):
                if np.any(np.abs(x0[i] - x0[j]) > self.coupling):
                    raise InfeasibleMpcError(f"agents {i} and {j} start {np.abs(x0[i] - x0[j]).max():.4g} apart, "
                                             f"more than the coupling's {self.coupling:g}")  # fmt: skip

    def local_plan(self, x0: np.ndarray, others: Mapping[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Agent's plan from ``x0`` (d,) keeping within the coupling of each of the
        ``others``' planned states (T, d) at t = 0..T-1, by label: its states (T + 1, d)
        and inputs (T, d).

        :raises InfeasibleMpcError: naming the constraint that leaves no plan: the
            state's bound, or the first of the others whose plan it cannot keep up with.
        """
        x0 = np.asarray(x0, dtype=float)
        try:
            return self._solve(x0[None], [list(others.values())])
        except InfeasibleMpcError:
            if np.any(np.abs(x0) > self.x_max):
                raise InfeasibleMpcError(
                    f"the state {np.round(x0, 4).tolist()} is outside |x| <= {self.x_max:g}"
                ) from None
            for j, plan in others.items():
                try:
                    self._solve(x0[None], [[plan]])
                except InfeasibleMpcError:
                    raise InfeasibleMpcError(
                        f"no plan from {np.round(x0, 4).tolist()} with |u| <= {self.u_max:g} keeps within "
                        f"{self.coupling:g} of agent {j}'s plan, which starts at {np.round(plan[0], 4).tolist()}"
                    ) from None
            raise

    def central_plan(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every agent's plan at once, from ``x0`` (N, d): states (N, T + 1, d), inputs (N, T, d)."""
        return self._solve(np.asarray(x0, dtype=float), [[] for _ in x0], coupled=True)

    def first_plan(self, x0: np.ndarray) -> np.ndarray:
        """What the others see of an agent's plan before its first (T, d): its state
        ``x0`` (d,) held still, a plan every feasible start can keep (u = 0)."""
        return np.repeat(np.asarray(x0, dtype=float)[None], self.horizon, axis=0)

    def continue_plan(self, states: np.ndarray) -> np.ndarray:
        """A plan (states at t = 0..T) as the next step's others see it (T, d): its
        states at t = 1..T-1, and the last one moved by the LQR terminal controller, as
        ChoiRbot's ``traj_continuation`` does."""
        t = self.horizon
        closed = np.eye(self.d) + self.ts * self.lqr_gain
        return np.vstack([states[1:t], states[t : t + 1] @ closed.T])

    def qp(self, x0: np.ndarray, others: list[list[np.ndarray]], coupled: bool = False) -> Qp:
        """The QP over ``len(x0)`` agents' states and inputs (z: each agent's x(0..T),
        then its u(0..T-1)); ``others[a]``: the plans agent a keeps the coupling with;
        ``coupled``: the agents' own pairs too (the centralised MPC)."""
        n, d, t = len(x0), x0.shape[1], self.horizon
        if d != self.d:
            raise ValueError(f"the states have {d} coordinates, the weights {self.d}")
        size = (2 * t + 1) * d  # one agent's variables
        xs = lambda a, k: a * size + k * d + np.arange(d)  # noqa: E731 - agent a's x(k)
        us = lambda a, k: a * size + (t + 1) * d + k * d + np.arange(d)  # noqa: E731
        eq_rows, eq_b, in_rows, in_b = [], [], [], []
        for a in range(n):
            for c in range(d):
                eq_rows.append({xs(a, 0)[c]: 1.0})
                eq_b.append(x0[a, c])
            for k in range(t):
                for c in range(d):
                    eq_rows.append({xs(a, k + 1)[c]: 1.0, xs(a, k)[c]: -1.0, us(a, k)[c]: -self.ts})
                    eq_b.append(0.0)
                    for sign in (1.0, -1.0):
                        in_rows.append({xs(a, k)[c]: sign})
                        in_b.append(self.x_max)
                        in_rows.append({us(a, k)[c]: sign})
                        in_b.append(self.u_max)
                        for plan in others[a]:  # |x_a(k) - x_j(k)| <= coupling, x_j(k) given
                            in_rows.append({xs(a, k)[c]: sign})
                            in_b.append(self.coupling + sign * plan[k, c])
                        if coupled:
                            for b in range(a + 1, n):
                                in_rows.append({xs(a, k)[c]: sign, xs(b, k)[c]: -sign})
                                in_b.append(self.coupling)
        zero = np.zeros((d, d))
        agent = [2 * self.q] * t + [zero] + [2 * self.r] * t  # x(0..T-1), x(T) free of cost, u(0..T-1)
        rows = eq_rows + in_rows
        matrix = sp.csc_matrix(
            (
                [v for r in rows for v in r.values()],
                ([i for i, r in enumerate(rows) for _ in r], [j for r in rows for j in r]),
            ),
            shape=(len(rows), n * size),
        )
        return Qp(sp.block_diag(agent * n, format="csc"), matrix, np.array(eq_b + in_b), len(eq_rows))

    def _solve(self, x0: np.ndarray, others: list[list[np.ndarray]], coupled: bool = False):
        """The plans the QP gives (:meth:`qp`), solved by Clarabel."""
        n, d, t = len(x0), x0.shape[1], self.horizon
        z = self.qp(x0, others, coupled).solve().reshape(n, (2 * t + 1) * d)
        states, inputs = z[:, : (t + 1) * d].reshape(n, t + 1, d), z[:, (t + 1) * d :].reshape(n, t, d)
        return (states, inputs) if coupled else (states[0], inputs[0])


def agent_step(mpc: Mpc, i: int, x: np.ndarray, plans: Mapping[int, np.ndarray]) -> tuple[np.ndarray, ...]:
    """Agent ``i``'s update of a step, from its state ``x`` (d,) and every agent's
    plan as it knows them (by label, (T, d) each; its own is left out): its input (d,),
    within ``u_max`` (the solver's 1e-8 off cut), its plan as the rest of this step
    sees it (T, d), and as the next step's sees it (:meth:`Mpc.continue_plan`).

    :raises InfeasibleMpcError: naming what leaves it no plan.
    """
    states, inputs = mpc.local_plan(x, {j: plan for j, plan in plans.items() if j != i})
    return np.clip(inputs[0], -mpc.u_max, mpc.u_max), states[: mpc.horizon], mpc.continue_plan(states)


@dataclass(frozen=True)
class ClosedLoop:
    """A closed loop's states (steps + 1, N, d) and inputs (steps, N, d), and how long
    each of its QPs took to solve (s, in the order solved)."""

    states: np.ndarray
    inputs: np.ndarray
    qp_s: tuple[float, ...]

    def cost(self, mpc: Mpc) -> float:
        """Sum over steps and agents of x' Q x + u' R u."""
        x, u = self.states[:-1], self.inputs
        return float(np.einsum("kni,ij,knj->", x, mpc.q, x) + np.einsum("kni,ij,knj->", u, mpc.r, u))


def closed_loop(mpc: Mpc, x0: np.ndarray, steps: int, *, central: bool = False) -> ClosedLoop:
    """The team's closed loop from ``x0`` (N, d) under the distributed MPC (agents in
    label order, as each robot's guidance does) or the centralised one. The plans start
    as the states held still (:meth:`Mpc.first_plan`).

    :raises InfeasibleMpcError: for a start that breaks a constraint, or a step's QP
        that has no solution.
    """
    x = np.array(x0, dtype=float)
    mpc.check_start(x)
    plans = {i: mpc.first_plan(x[i]) for i in range(len(x))}  # what the others see of each agent's plan
    states, inputs, qp_s = [x.copy()], [], []
    for _ in range(steps):
        u, shifted = np.zeros_like(x), dict(plans)
        for i in range(1 if central else len(x)):  # in label order: those before i have planned this step
            begun = time.perf_counter()
            if central:
                u = np.clip(mpc.central_plan(x)[1][:, 0], -mpc.u_max, mpc.u_max)
            else:
                u[i], plans[i], shifted[i] = agent_step(mpc, i, x[i], plans)
            qp_s.append(time.perf_counter() - begun)
        plans, x = shifted, x + mpc.ts * u
        states.append(x.copy())
        inputs.append(u)
    return ClosedLoop(np.array(states), np.array(inputs), tuple(qp_s))

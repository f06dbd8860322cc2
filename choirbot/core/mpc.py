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

from dataclasses import dataclass
from math import sqrt

import clarabel
import numpy as np
import scipy.sparse as sp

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


@dataclass(frozen=True)
class Mpc:
    """The problem: ``horizon`` steps of ``ts`` s, the bounds, the coupling distance,
    and the weights ``q`` and ``r`` (Q = q I, R = r I, positive)."""

    horizon: int = 10
    ts: float = 1.0
    x_max: float = 10.0
    u_max: float = 0.5
    coupling: float = 2.0
    q: float = 1.0
    r: float = 1.0

    def __post_init__(self) -> None:
        for name in ("ts", "x_max", "u_max", "coupling", "q", "r"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.horizon < 1:
            raise ValueError(f"the horizon must be at least 1 step, got {self.horizon}")

    @property
    def lqr_gain(self) -> float:
        """The terminal controller ``u = K x`` of the plans' continuation (ChoiRbot's,
        for Q = R = I: the scalar Riccati equation's solution)."""
        p = (1 + sqrt(1 + 4 / self.ts**2)) / 2
        return -self.ts * p / (1 + p * self.ts**2)

    def check_start(self, x0: np.ndarray) -> None:
        """:raises InfeasibleMpcError: naming the agent and the constraint a start breaks."""
        for i, x in enumerate(x0):
            if np.any(np.abs(x) > self.x_max):
                raise InfeasibleMpcError(f"agent {i} starts at {x.tolist()}, outside |x| <= {self.x_max:g}")
        for i in range(len(x0)):
            for j in range(i + 1, len(x0)):
                if np.any(np.abs(x0[i] - x0[j]) > self.coupling):
                    raise InfeasibleMpcError(f"agents {i} and {j} start {np.abs(x0[i] - x0[j]).max():g} apart, "
                                             f"more than the coupling's {self.coupling:g}")  # fmt: skip

    def local_plan(self, x0: np.ndarray, others: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Agent's plan from ``x0`` (d,) keeping within the coupling of each of the
        ``others``' planned states (T, d) at t = 0..T-1: its states (T + 1, d) and inputs (T, d)."""
        return self._solve(np.asarray(x0, dtype=float)[None], [list(others)])

    def central_plan(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every agent's plan at once, from ``x0`` (N, d): states (N, T + 1, d), inputs (N, T, d)."""
        return self._solve(np.asarray(x0, dtype=float), [[] for _ in x0], coupled=True)

    def continue_plan(self, states: np.ndarray) -> np.ndarray:
        """A plan (states at t = 0..T) as the next step's others see it (T, d): its
        states at t = 1..T-1, and the last one moved by the LQR terminal controller, as
        ChoiRbot's ``traj_continuation`` does."""
        t = self.horizon
        return np.vstack([states[1:t], (1 + self.ts * self.lqr_gain) * states[t : t + 1]])

    def qp(self, x0: np.ndarray, others: list[list[np.ndarray]], coupled: bool = False) -> Qp:
        """The QP over ``len(x0)`` agents' states and inputs (z: each agent's x(0..T),
        then its u(0..T-1)); ``others[a]``: the plans agent a keeps the coupling with;
        ``coupled``: the agents' own pairs too (the centralised MPC)."""
        n, d, t = len(x0), x0.shape[1], self.horizon
        size = (2 * t + 1) * d  # one agent's variables
        xs = lambda a, k: a * size + k * d + np.arange(d)  # noqa: E731 - agent a's x(k)
        us = lambda a, k: a * size + (t + 1) * d + k * d + np.arange(d)  # noqa: E731
        eq_rows, eq_b, in_rows, in_b = [], [], [], []

        def row(entries: dict[int, float], into: list) -> None:
            into.append(entries)

        for a in range(n):
            for c in range(d):
                row({xs(a, 0)[c]: 1.0}, eq_rows)
                eq_b.append(x0[a, c])
            for k in range(t):
                for c in range(d):
                    row({xs(a, k + 1)[c]: 1.0, xs(a, k)[c]: -1.0, us(a, k)[c]: -self.ts}, eq_rows)
                    eq_b.append(0.0)
                    for sign in (1.0, -1.0):
                        row({xs(a, k)[c]: sign}, in_rows)
                        in_b.append(self.x_max)
                        row({us(a, k)[c]: sign}, in_rows)
                        in_b.append(self.u_max)
                        for plan in others[a]:  # |x_a(k) - x_j(k)| <= coupling, x_j(k) given
                            row({xs(a, k)[c]: sign}, in_rows)
                            in_b.append(self.coupling + sign * plan[k, c])
                        if coupled:
                            for b in range(a + 1, n):
                                row({xs(a, k)[c]: sign, xs(b, k)[c]: -sign}, in_rows)
                                in_b.append(self.coupling)
        weights = np.zeros(n * size)
        for a in range(n):
            for k in range(t):
                weights[xs(a, k)], weights[us(a, k)] = self.q, self.r
        rows = eq_rows + in_rows
        matrix = sp.csc_matrix(
            (
                [v for r in rows for v in r.values()],
                ([i for i, r in enumerate(rows) for _ in r], [j for r in rows for j in r]),
            ),
            shape=(len(rows), n * size),
        )
        return Qp(sp.diags(2 * weights, format="csc"), matrix, np.array(eq_b + in_b), len(eq_rows))

    def _solve(self, x0: np.ndarray, others: list[list[np.ndarray]], coupled: bool = False):
        """The plans the QP gives (:meth:`qp`), solved by Clarabel."""
        n, d, t = len(x0), x0.shape[1], self.horizon
        z = self.qp(x0, others, coupled).solve().reshape(n, (2 * t + 1) * d)
        states, inputs = z[:, : (t + 1) * d].reshape(n, t + 1, d), z[:, (t + 1) * d :].reshape(n, t, d)
        return (states, inputs) if coupled else (states[0], inputs[0])


def closed_loop(mpc: Mpc, x0: np.ndarray, steps: int, *, central: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The team's states (steps + 1, N, d) and inputs (steps, N, d) under the
    distributed MPC (agents in label order, as each robot's guidance does) or the
    centralised one. The plans start as the states held still (u = 0).

    :raises InfeasibleMpcError: for a start that breaks a constraint, or a step's QP
        that has no solution.
    """
    x = np.array(x0, dtype=float)
    mpc.check_start(x)
    n, t = x.shape[0], mpc.horizon
    plans = [np.repeat(x[i][None], t, axis=0) for i in range(n)]  # what the others see of each agent's plan
    states, inputs = [x.copy()], []
    for _ in range(steps):
        if central:
            u = mpc.central_plan(x)[1][:, 0]
        else:
            u, shifted = np.zeros_like(x), list(plans)
            for i in range(n):  # in label order: those before i have planned this step already
                xi, ui = mpc.local_plan(x[i], [plans[j] for j in range(n) if j != i])
                plans[i], shifted[i], u[i] = xi[:t], mpc.continue_plan(xi), ui[0]
            plans = shifted
        u = np.clip(u, -mpc.u_max, mpc.u_max)  # the solver's 1e-8: a robot's command within its limit
        x = x + mpc.ts * u
        states.append(x.copy())
        inputs.append(u)
    return np.array(states), np.array(inputs)


def cost(mpc: Mpc, states: np.ndarray, inputs: np.ndarray) -> float:
    """The closed loop's cost: sum over steps and agents of q |x|^2 + r |u|^2."""
    return float(mpc.q * np.sum(states[:-1] ** 2) + mpc.r * np.sum(inputs**2))

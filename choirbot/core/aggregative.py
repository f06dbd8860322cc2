"""Aggregative optimisation: distributed aggregative gradient tracking (Li, Carnevale and
Notarstefano, 2022) on ChoiRbot's multi-robot surveillance, in plain numpy (no rclpy).

Robot i chooses its position ``x_i`` (d numbers); the cost couples the robots only
through an aggregate, the team's barycentre ``sigma(x) = mean_i x_i``:

    min_x  sum_i f_i(x_i, sigma(x)),
    f_i(x_i, s) = g_int |x_i - p_i|^2 + g_tgt |s - b|^2 + g_shape |x_i - s|^2

(ChoiRbot's ``AggregativeOptimizer``: each robot drawn to its intruder ``p_i``, the
barycentre to the target ``b``, and each robot kept near the barycentre). No robot knows
sigma: each tracks it (``s_i``) and the mean of the cost's gradients in it (``y_i``)
with its neighbours, by a doubly stochastic weight matrix ``W``:

    x_i+ = x_i - alpha (grad_1 f_i(x_i, s_i) + y_i)
    s_i+ = sum_j W_ij s_j + x_i+ - x_i
    y_i+ = sum_j W_ij y_j + grad_2 f_i(x_i+, s_i+) - grad_2 f_i(x_i, s_i)

(``phi_i(x) = x``, so its Jacobian is the identity). The optimum is in closed form
(:meth:`Surveillance.optimum`), which the tests check against ``scipy.optimize.minimize``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from choirbot.core.graphs import neighbors


@dataclass(frozen=True)
class Surveillance:
    """The surveillance cost's shared terms: the ``target`` (d,) and the weights of its
    three terms (each at least 0; ``g_int + g_tgt`` and ``g_int + g_shape`` positive, so
    that the optimum is one). Robot i's own term is its intruder ``p_i``."""

    target: np.ndarray
    g_int: float = 1.0
    g_tgt: float = 1.0
    g_shape: float = 0.0

    def __post_init__(self) -> None:
        if min(self.g_int, self.g_tgt, self.g_shape) < 0 or self.g_int + self.g_tgt <= 0:
            raise ValueError(f"the cost's weights must be >= 0 with g_int + g_tgt > 0, got "
                             f"{self.g_int}, {self.g_tgt}, {self.g_shape}")  # fmt: skip
        if self.g_int + self.g_shape <= 0:
            raise ValueError("g_int + g_shape must be positive: else a robot's position is not determined")

    def local(self, p: np.ndarray, x: np.ndarray, s: np.ndarray) -> float:
        """f_i(x_i, s), for the robot whose intruder is ``p``."""
        return float(self.g_int * np.sum((x - p) ** 2) + self.g_tgt * np.sum((s - self.target) ** 2)
                     + self.g_shape * np.sum((x - s) ** 2))  # fmt: skip

    def total(self, intruders: np.ndarray, x: np.ndarray) -> float:
        """The team's cost at positions ``x`` (N, d), robot i's intruder ``intruders[i]``."""
        sigma = x.mean(axis=0)
        return sum(self.local(p, xi, sigma) for p, xi in zip(intruders, x, strict=True))

    def grad_x(self, p: np.ndarray, x: np.ndarray, s: np.ndarray) -> np.ndarray:
        """grad_1 f_i: with respect to the robot's own position."""
        return 2 * self.g_int * (x - p) + 2 * self.g_shape * (x - s)

    def grad_s(self, x: np.ndarray, s: np.ndarray) -> np.ndarray:
        """grad_2 f_i: with respect to the aggregate."""
        return 2 * self.g_tgt * (s - self.target) - 2 * self.g_shape * (x - s)

    def optimum(self, intruders: np.ndarray) -> np.ndarray:
        """The minimiser (N, d). Setting the gradient to zero, each coordinate gives
        ``(g_int + g_shape) x_i + (g_tgt - g_shape) sigma = g_int p_i + g_tgt b``; summed
        over the robots, ``sigma = (g_int mean(p) + g_tgt b) / (g_int + g_tgt)``."""
        p, b = np.asarray(intruders, dtype=float), np.asarray(self.target, dtype=float)
        sigma = (self.g_int * p.mean(axis=0) + self.g_tgt * b) / (self.g_int + self.g_tgt)
        return (self.g_int * p + self.g_tgt * b - (self.g_tgt - self.g_shape) * sigma) / (self.g_int + self.g_shape)


@dataclass(frozen=True)
class Intruders:
    """Where the intruders are at sim time t (s): each on a circle of ``radius`` about
    its ``centres`` row (N, d), once round every ``period_s``, their phases ``2 pi i / N``
    apart (so their mean, and the optimal barycentre, stay still); ``radius`` 0: still."""

    centres: np.ndarray
    radius: float = 0.0
    period_s: float = 60.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "centres", np.asarray(self.centres, dtype=float))
        if self.radius < 0 or not self.period_s > 0:
            raise ValueError(f"the intruders' radius must be >= 0 and their period positive, got {self.radius}, "
                             f"{self.period_s}")  # fmt: skip

    def at(self, t: float) -> np.ndarray:
        """Every intruder at ``t`` (N, d)."""
        return np.array([self.of(i, t) for i in range(len(self.centres))])

    def of(self, i: int, t: float) -> np.ndarray:
        """Intruder ``i`` at ``t`` (d,)."""
        return moving_intruder(self.centres[i], i, len(self.centres), self.radius, self.period_s, t)


def moving_intruder(centre: np.ndarray, i: int, n: int, radius: float, period_s: float, t: float) -> np.ndarray:
    """Intruder ``i`` of ``n`` at sim time ``t``, as :class:`Intruders` moves it: what a
    robot that knows only its own intruder computes."""
    phase = 2 * np.pi * (t / period_s + i / n)
    return np.asarray(centre, dtype=float) + radius * np.array([np.cos(phase), np.sin(phase)])


def metropolis_weight(degree: float, their_degree: float) -> float:
    """The Metropolis-Hastings weight of an edge between robots of these degrees."""
    return 1.0 / (1.0 + max(degree, their_degree))


def metropolis_weights(adjacency: np.ndarray) -> np.ndarray:
    """The Metropolis-Hastings weights of an undirected graph: ``W_ij = 1 / (1 +
    max(d_i, d_j))`` for neighbours, the rest of the row on the diagonal. Doubly
    stochastic, as the algorithm needs; each robot computes its row from its own and its
    neighbours' degrees."""
    a = (np.asarray(adjacency) != 0).astype(float)
    if not np.array_equal(a, a.T):
        raise ValueError("Metropolis weights need an undirected graph")
    degree = a.sum(axis=1)
    w = a * np.vectorize(metropolis_weight)(degree[:, None], degree[None, :])
    np.fill_diagonal(w, 1.0 - w.sum(axis=1))
    return w


class AggregativeAgent:
    """One robot's side of aggregative gradient tracking: its position iterate ``x``,
    its trackers ``s`` (of the barycentre) and ``y`` (of the gradients' mean in it).

    A round: :meth:`message` (``[s, y]``, (2, d)) goes to the neighbours, and
    :meth:`update` takes theirs with this robot's row of the weights."""

    def __init__(self, cost: Surveillance, intruder: np.ndarray, x0: np.ndarray, stepsize: float) -> None:
        if not stepsize > 0:
            raise ValueError(f"the step size must be positive, got {stepsize}")
        self.cost, self.intruder, self.stepsize = cost, np.asarray(intruder, dtype=float), stepsize
        self.x = np.asarray(x0, dtype=float).copy()
        self.s = self.x.copy()  # phi_i(x_i)
        self.y = cost.grad_s(self.x, self.s)

    def message(self) -> np.ndarray:
        return np.stack([self.s, self.y])

    def update(self, own_weight: float, received: list[tuple[float, np.ndarray]]) -> None:
        """One round: this robot's row of W, its own entry and each in-neighbour's with
        that neighbour's :meth:`message`."""
        x = self.x - self.stepsize * (self.cost.grad_x(self.intruder, self.x, self.s) + self.y)
        mixed = own_weight * self.message() + sum(w * m for w, m in received)
        s = mixed[0] + x - self.x
        y = mixed[1] + self.cost.grad_s(x, s) - self.cost.grad_s(self.x, self.s)
        self.x, self.s, self.y = x, s, y


def aggregative_tracking(cost: Surveillance, intruders: Intruders, adjacency: np.ndarray, x0: np.ndarray,
                         stepsize: float, rounds: int, round_s: float = 0.05) -> np.ndarray:  # fmt: skip
    """Every robot's iterate after ``rounds`` synchronous rounds (N, d), each robot an
    :class:`AggregativeAgent` talking to its neighbours only, as each robot's guidance
    runs one; round k (of ``round_s`` s) sees the intruders where they are at its start."""
    w = metropolis_weights(adjacency)
    n = len(x0)
    agents = [AggregativeAgent(cost, intruders.of(i, 0.0), x0[i], stepsize) for i in range(n)]
    heard = [neighbors(adjacency, i)[0] for i in range(n)]
    for k in range(rounds):
        sent = [agent.message() for agent in agents]
        for i, agent in enumerate(agents):
            agent.intruder = intruders.of(i, k * round_s)
            agent.update(float(w[i, i]), [(float(w[i, j]), sent[j]) for j in heard[i]])
    return np.array([agent.x for agent in agents])

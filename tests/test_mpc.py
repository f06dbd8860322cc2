"""Distributed MPC (Richards and How, 2007) on ChoiRbot's example, judged by the
centralised MPC of the same problem (one QP over every agent, the same solver): every
constraint holds at every step, the states reach the origin, and the closed-loop
costs agree; the coupling binds when the others' plans ask it to."""

from __future__ import annotations

import numpy as np
import pytest

from choirbot.core.mpc import InfeasibleMpcError, Mpc, closed_loop, cost


def choirbot_start() -> np.ndarray:
    """ChoiRbot's launch file: np.random.seed(10); uniform(5, 5.5, N), N = 4."""
    np.random.seed(10)
    return np.random.uniform(5, 5.5, 4)[:, None]


def margins(mpc: Mpc, states: np.ndarray, inputs: np.ndarray) -> dict[str, float]:
    """Each constraint's worst margin over the run (negative: broken)."""
    pairs = np.abs(states[:, :, None] - states[:, None, :]).max()
    return {"x": mpc.x_max - np.abs(states).max(), "u": mpc.u_max - np.abs(inputs).max(),
            "coupling": mpc.coupling - pairs}  # fmt: skip


@pytest.mark.parametrize("start", ["choirbot", "spread", "planar"])
def test_the_distributed_mpc_keeps_every_constraint_and_costs_what_the_centralised_one_does(start):
    mpc = Mpc()
    x0 = {"choirbot": choirbot_start(), "spread": np.array([[6.9], [5.0], [5.5], [6.0]]),
          "planar": np.random.default_rng(3).uniform([2.0, -1.0], [3.5, 0.5], (4, 2))}[start]  # fmt: skip
    states, inputs = closed_loop(mpc, x0, 40)
    central = closed_loop(mpc, x0, 40, central=True)
    assert min(margins(mpc, states, inputs).values()) >= 0
    assert min(margins(mpc, *central).values()) >= 0
    assert np.abs(states[-1]).max() < 0.05
    assert cost(mpc, states, inputs) == pytest.approx(cost(mpc, *central), rel=0.05)


def test_the_coupling_binds_when_another_agents_plan_stays_put():
    mpc = Mpc()
    states, inputs = mpc.local_plan(np.array([5.0]), [np.full((mpc.horizon, 1), 3.0)])  # the other holds at 3
    assert states[: mpc.horizon].min() == pytest.approx(1.0, abs=1e-6)  # it stops 2 m short of the origin
    assert np.abs(inputs).max() <= mpc.u_max + 1e-8


def test_a_start_or_a_step_that_cannot_be_kept_is_named():
    mpc = Mpc()
    with pytest.raises(InfeasibleMpcError, match="agents 0 and 1 start 3 apart, more than the coupling's 2"):
        closed_loop(mpc, np.array([[5.0], [2.0]]), 5)
    with pytest.raises(InfeasibleMpcError, match=r"agent 1 starts at \[11.0\], outside"):
        closed_loop(mpc, np.array([[9.5], [11.0]]), 5)
    with pytest.raises(InfeasibleMpcError, match="no plan keeps every constraint"):
        mpc.local_plan(np.array([5.0]), [np.zeros((mpc.horizon, 1))])  # 5 m from a neighbour held at 0
    with pytest.raises(ValueError, match="u_max must be positive"):
        Mpc(u_max=0.0)

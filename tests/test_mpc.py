"""Distributed MPC (Richards and How, 2007) on ChoiRbot's example, judged by the
centralised MPC of the same problem (one QP over every agent, the same solver): every
constraint holds at every step, the states reach the origin, and the closed-loop
costs agree; the coupling binds when the others' plans ask it to."""

from __future__ import annotations

from math import sqrt

import numpy as np
import pytest

from choirbot.core.mpc import ClosedLoop, InfeasibleMpcError, Mpc, closed_loop


def choirbot_start() -> np.ndarray:
    """ChoiRbot's launch file: np.random.seed(10); uniform(5, 5.5, N), N = 4."""
    np.random.seed(10)
    return np.random.uniform(5, 5.5, 4)[:, None]


def margins(mpc: Mpc, loop: ClosedLoop) -> dict[str, float]:
    """Each constraint's worst margin over the run (negative: broken)."""
    states = loop.states
    pairs = np.abs(states[:, :, None] - states[:, None, :]).max()
    return {"x": mpc.x_max - np.abs(states).max(), "u": mpc.u_max - np.abs(loop.inputs).max(),
            "coupling": mpc.coupling - pairs}  # fmt: skip


@pytest.mark.parametrize("start", ["choirbot", "spread", "planar"])
def test_the_distributed_mpc_keeps_every_constraint_and_costs_what_the_centralised_one_does(start):
    x0 = {"choirbot": choirbot_start(), "spread": np.array([[6.9], [5.0], [5.5], [6.0]]),
          "planar": np.random.default_rng(3).uniform([2.0, -1.0], [3.5, 0.5], (4, 2))}[start]  # fmt: skip
    d = x0.shape[1]
    mpc = Mpc(q=np.eye(d), r=np.eye(d) if d == 1 else np.diag([1.0, 2.0]))
    loop = closed_loop(mpc, x0, 40)
    central = closed_loop(mpc, x0, 40, central=True)
    assert min(margins(mpc, loop).values()) >= 0
    assert min(margins(mpc, central).values()) >= 0
    assert np.abs(loop.states[-1]).max() < 0.05
    assert loop.cost(mpc) == pytest.approx(central.cost(mpc), rel=0.05)
    assert len(loop.qp_s) == 40 * len(x0) and len(central.qp_s) == 40


def test_the_terminal_controller_is_choirbots_closed_form_for_q_r_identity_and_the_lqr_otherwise():
    for ts in (1.0, 0.5):
        p = (1 + sqrt(1 + 4 / ts**2)) / 2  # ChoiRbot's traj_continuation
        assert Mpc(ts=ts).lqr_gain == pytest.approx(np.array([[-ts * p / (1 + p * ts**2)]]), abs=1e-12)
    mpc = Mpc(q=np.diag([1.0, 4.0]), r=np.eye(2))
    k = mpc.lqr_gain
    p4 = (4 + sqrt(16 + 16)) / 2  # the scalar Riccati equation p^2 = q (p + r), q = 4, r = 1, ts = 1
    assert k == pytest.approx(np.diag([mpc.lqr_gain[0, 0], -p4 / (1 + p4)]), abs=1e-12)


def test_the_coupling_binds_when_another_agents_plan_stays_put():
    mpc = Mpc()
    states, inputs = mpc.local_plan(np.array([5.0]), {2: np.full((mpc.horizon, 1), 3.0)})  # agent 2 holds at 3
    assert states[: mpc.horizon].min() == pytest.approx(1.0, abs=1e-6)  # it stops 2 m short of the origin
    assert np.abs(inputs).max() <= mpc.u_max + 1e-8


def test_a_start_or_a_step_that_cannot_be_kept_is_named():
    mpc = Mpc()
    with pytest.raises(InfeasibleMpcError, match="agents 0 and 1 start 3 apart, more than the coupling's 2"):
        closed_loop(mpc, np.array([[5.0], [2.0]]), 5)
    with pytest.raises(InfeasibleMpcError, match=r"agent 1 starts at \[11.0\], outside"):
        closed_loop(mpc, np.array([[9.5], [11.0]]), 5)
    near, far = np.full((mpc.horizon, 1), 4.0), np.zeros((mpc.horizon, 1))
    with pytest.raises(
        InfeasibleMpcError, match=r"with \|u\| <= 0.5 keeps within 2 of agent 3's plan, which starts at"
    ):
        mpc.local_plan(np.array([5.0]), {1: near, 3: far})  # 5 m from agent 3, held at 0
    with pytest.raises(InfeasibleMpcError, match=r"the state \[12.0\] is outside \|x\| <= 10"):
        mpc.local_plan(np.array([12.0]), {1: near})


@pytest.mark.parametrize(
    ("weights", "message"),
    [({"u_max": 0.0}, "u_max must be positive"),
     ({"q": np.array([[1.0, 0.0]])}, r"Q must be a square matrix, got shape \(1, 2\)"),
     ({"r": np.diag([1.0, -1.0]), "q": np.eye(2)}, "R must be positive definite, but its least eigenvalue is -1"),
     ({"q": np.array([[1.0, 2.0], [0.0, 1.0]]), "r": np.eye(2)}, "Q must be symmetric"),
     ({"q": np.eye(2)}, "Q is 2 x 2 but R is 1 x 1: they must be the same size")],
)  # fmt: skip
def test_bad_weights_and_bounds_are_named(weights, message):
    with pytest.raises(ValueError, match=message):
        Mpc(**weights)

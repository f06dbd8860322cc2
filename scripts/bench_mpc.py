#!/usr/bin/env python3
"""Which QP solver the MPC uses, measured: Clarabel against OSQP on the same QPs; and
what the optimisation laws cost on robots: QP time per step, rounds per iterate.

    python3 run.py python scripts/bench_mpc.py [--steps S] [--repeat R] [--no-runs]

Runs ChoiRbot's MPC example (4 agents from its start, choirbot.core.mpc) in closed
loop, keeps every QP the agents solve on the way, and solves each again with Clarabel
(interior point, the project's choice) and with OSQP (ADMM, its default tolerances and
with 1e-8 ones), side by side: the time per QP, the largest constraint violation and
the largest difference in cost from Clarabel's. Prints each and the ratios.

Then runs the MPC scenarios (``mpc.yaml``, ``mpc_planar.yaml``) and the aggregative
one (lockstep, ``single``) and prints, from each run's ``metrics.json``: the robots'
QP time per step (each robot's mean, and the largest) beside the centralised MPC's,
which the run times in the runner's process; and rounds per iterate (an iterate: an
MPC sample, an aggregative step), with the rounds and sim time to converge.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import osqp
import scipy.sparse as sp

from choirbot.core.mpc import Mpc, Qp, agent_step
from choirbot.core.scenario import load_scenario
from choirbot.runner import run

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"


def choirbot_start() -> np.ndarray:
    np.random.seed(10)
    return np.random.uniform(5, 5.5, 4)[:, None]


def the_qps(mpc: Mpc, steps: int) -> list[Qp]:
    """Every agent's QP of a closed loop (the distributed MPC's order)."""
    x = choirbot_start()
    plans, qps = {i: mpc.first_plan(x[i]) for i in range(len(x))}, []
    for _ in range(steps):
        u, shifted = np.zeros_like(x), dict(plans)
        for i in range(len(x)):
            qps.append(mpc.qp(x[i][None], [[plans[j] for j in plans if j != i]]))
            u[i], plans[i], shifted[i] = agent_step(mpc, i, x[i], plans)
        plans, x = shifted, x + mpc.ts * u
    return qps


def with_osqp(qp: Qp, eps: float | None) -> np.ndarray:
    lower = np.concatenate([qp.b[: qp.equalities], np.full(len(qp.b) - qp.equalities, -np.inf)])
    solver = osqp.OSQP()
    tolerances = {} if eps is None else {"eps_abs": eps, "eps_rel": eps, "polishing": True}
    solver.setup(sp.triu(qp.p, format="csc"), np.zeros(qp.p.shape[0]), qp.a, lower, qp.b, verbose=False,
                 **tolerances)  # fmt: skip
    return solver.solve().x


def violation(qp: Qp, z: np.ndarray) -> float:
    r = qp.a @ z - qp.b
    return float(max(np.abs(r[: qp.equalities]).max(), max(r[qp.equalities :].max(), 0.0)))


def timed(solve, qps: list[Qp], repeat: int) -> tuple[float, list[np.ndarray]]:
    start = time.perf_counter()
    for _ in range(repeat):
        out = [solve(qp) for qp in qps]
    return (time.perf_counter() - start) / (repeat * len(qps)), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20, help="closed-loop steps (4 QPs each)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-runs", action="store_true", help="the solvers only, no scenario runs")
    args = parser.parse_args()
    qps = the_qps(Mpc(), args.steps)
    reference_s, reference = timed(Qp.solve, qps, args.repeat)
    cost = [float(z @ qp.p @ z / 2) for qp, z in zip(qps, reference, strict=True)]
    print(f"{len(qps)} QPs of {qps[0].p.shape[0]} variables, {len(qps[0].b)} constraints")
    print(f"{'solver':24} {'ms per QP':>9} {'worst violation':>15} {'worst cost gap':>14} {'x Clarabel':>10}")
    rows = [("Clarabel", reference_s, reference), *[
        (name, *timed(lambda qp, eps=eps: with_osqp(qp, eps), qps, args.repeat))
        for name, eps in (("OSQP, default tolerances", None), ("OSQP, 1e-8, polished", 1e-8))]]  # fmt: skip
    for name, seconds, solutions in rows:
        worst = max(violation(qp, z) for qp, z in zip(qps, solutions, strict=True))
        gap = max(abs(float(z @ qp.p @ z / 2) - c) for qp, z, c in zip(qps, solutions, cost, strict=True))
        print(f"{name:24} {seconds * 1e3:9.3f} {worst:15.2e} {gap:14.2e} {seconds / reference_s:10.2f}")

    if not args.no_runs:
        print()
        on_robots()


def on_robots() -> None:
    """QP time per step and rounds per iterate, from runs of the scenarios."""
    print(f"{'scenario':22} {'robot QP ms mean/max':>20} {'centralised ms':>14} {'x robot':>7} "
          f"{'rounds/iterate':>14} {'rounds to 5 cm':>14} {'sim s':>6}")  # fmt: skip
    with tempfile.TemporaryDirectory() as folder:
        for name in ("mpc", "mpc_planar", "aggregative"):
            scenario = load_scenario(SCENARIOS / f"{name}.yaml")
            m = run(scenario, out=Path(folder) / name, plots=False).metrics
            rate, t = scenario.rate_hz, m["convergence_time_s"]
            rounds = f"{t * rate:14.0f}" if t is not None else f"{'never':>14}"
            if name.startswith("mpc"):
                figures = m["law_figures"].values()
                mean = np.mean([f["qp_ms_mean"] for f in figures])
                central = m["mpc"]["centralised_qp_ms"]["mean"]
                per_iterate = scenario.parameter("sample_s") * rate
                qp = f"{mean:9.2f}/{max(f['qp_ms_max'] for f in figures):<10.2f} {central:14.2f} {central / mean:7.2f}"
            else:
                per_iterate, qp = 1, f"{'(no QP)':>20} {'':14} {'':7}"
            print(f"{name:22} {qp} {per_iterate:14.0f} {rounds} {t or 0:6.1f}")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""What a distributed task assignment costs per solve, beside the same solves made centrally.

    python3 run.py python scripts/bench_tasks.py [--scenario FILE ...] [--repeat R]

Runs each task assignment scenario (lockstep, ``single`` layout) and reads back every
solve the team finished (``metrics.json``): its rounds of exchange, the sim time they
take at the guidance's rate, and the wall time from its first round to the last robot's
done (the whole team: messages over DDS, every robot's simplex). Then, in the same
process, times the same solves (the same robots' positions and tasks) made centrally:
the distributed simplex of :mod:`choirbot.core.simplex` with every agent in one loop,
and ``scipy.optimize.linear_sum_assignment``. Prints each, and the ratios.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from choirbot.core import graphs
from choirbot.core.scenario import load_scenario
from choirbot.core.simplex import assignment_program, distributed_simplex, robot_columns
from choirbot.core.task_metrics import FORBIDDEN
from choirbot.runner import run

SCENARIOS = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios"


def costs_of(solve: dict) -> tuple[np.ndarray, np.ndarray]:
    """A solve's cost matrix (robot x slot) and who may serve what."""
    positions, n = np.array(solve["positions"]), len(solve["positions"])
    costs, allowed = np.full((n, n), FORBIDDEN), np.zeros((n, n), dtype=bool)
    for task in solve["tasks"]:
        for i in task["allowed"]:
            allowed[i, task["slot"]] = True
            costs[i, task["slot"]] = float(np.linalg.norm(np.array(task["position"]) - positions[i]))
    return costs, allowed


def central_times(solves: list[dict], adjacency: np.ndarray, repeat: int) -> tuple[float, float]:
    """Mean wall seconds per solve: the distributed simplex in one loop, and scipy's."""
    n, diameter = adjacency.shape[0], graphs.diameter(adjacency)
    in_neighbors = [graphs.neighbors(adjacency, i)[0] for i in range(n)]
    cases = [costs_of(s) for s in solves]
    start = time.perf_counter()
    for _ in range(repeat):
        for costs, allowed in cases:
            program = assignment_program(np.where(allowed, costs, 0.0))
            held = [robot_columns(n, i, allowed) for i in range(n)]
            distributed_simplex(program, held, in_neighbors, diameter)
    simplex = (time.perf_counter() - start) / (repeat * len(cases))
    start = time.perf_counter()
    for _ in range(repeat):
        for costs, _ in cases:
            linear_sum_assignment(costs)
    scipy = (time.perf_counter() - start) / (repeat * len(cases))
    return simplex, scipy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default = [SCENARIOS / "task_assignment.yaml", SCENARIOS / "task_assignment_8.yaml"]
    parser.add_argument("--scenario", type=Path, nargs="+", default=default, help="task assignment scenarios")
    parser.add_argument("--repeat", type=int, default=20, help="times each central solve is repeated")
    args = parser.parse_args()
    print(f"{'scenario':24} {'N':>2} {'solves':>6} {'rounds':>11} {'sim s':>11} {'team wall s':>13} "
          f"{'simplex, one loop':>17} {'scipy':>8} {'team / loop':>11} {'loop / scipy':>12}")  # fmt: skip
    for path in args.scenario:
        scenario = load_scenario(path)
        with tempfile.TemporaryDirectory() as folder:
            result = run(path, out=Path(folder) / "run", plots=False)
        solves = [s for s in result.metrics["tasks"]["solves"] if "optimal" in s]
        rounds = np.array([s["rounds"] for s in solves])
        walls = np.array([s["wall_s"] for s in solves])
        simplex, scipy = central_times(solves, scenario.adjacency, args.repeat)
        rate = scenario.rate_hz
        print(f"{scenario.name:24} {scenario.n:2d} {len(solves):6d} {rounds.mean():5.1f}/{rounds.max():<5d} "
              f"{rounds.mean() / rate:5.2f}/{rounds.max() / rate:<5.2f} {walls.mean():6.3f}/{walls.max():<6.3f} "
              f"{simplex * 1e3:14.2f} ms {scipy * 1e6:5.0f} us {walls.mean() / simplex:11.1f} "
              f"{simplex / scipy:12.0f}")  # fmt: skip
    print("rounds, sim s and team wall s: mean/max per solve; the rest mean per solve")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""How the safety filter's closed-form QP compares with a maintained QP solver.

    python3 run.py python scripts/bench_safety.py [--robots K] [--repeat R]

On random robots' QPs (K sensed robots, a speed box), times
:func:`choirbot.core.safety.project_onto_halfplanes` (exact, closed form) against
quadprog (Goldfarb-Idnani, dense) on the same problems, side by side in one run, and
prints the ratio and the largest difference between their solutions.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import quadprog

from choirbot.core.safety import box_halfplanes, pair_halfplanes, project_onto_halfplanes


def problems(rng: np.random.Generator, count: int, k: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Robot i's QPs: k robots 0.3-1 m away, a nominal velocity up to 0.2 m/s, the box."""
    out = []
    box_A, box_b = box_halfplanes(0.2)
    for _ in range(count):
        angles, ranges = rng.uniform(0, 2 * np.pi, k), rng.uniform(0.31, 1.0, k)
        others = ranges[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        A, b = pair_halfplanes(np.zeros(2), others, 0.3, 100.0)
        out.append((rng.uniform(-0.2, 0.2, 2), np.vstack([A, box_A]), np.concatenate([b, box_b])))
    return out


def with_quadprog(u_nom: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    try:
        return quadprog.solve_qp(np.eye(2), u_nom, -A.T, -b, 0)[0]
    except ValueError:
        return None


def timed(solve, cases) -> tuple[float, list]:
    start = time.perf_counter()
    results = [solve(*case) for case in cases]
    return (time.perf_counter() - start) / len(cases), results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 4, 8], metavar="K", help="sensed robots")
    parser.add_argument("--repeat", type=int, default=2000, help="problems per K")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'K':>3} {'closed form (us)':>17} {'quadprog (us)':>14} {'ratio':>6} {'changed':>8} {'max diff':>9}")
    for k in args.robots:
        cases = problems(rng, args.repeat, k)
        ours_s, ours = timed(project_onto_halfplanes, cases)
        theirs_s, theirs = timed(with_quadprog, cases)
        diffs = [np.max(np.abs(a - b)) for a, b in zip(ours, theirs, strict=True) if a is not None and b is not None]
        agree = all((a is None) == (b is None) for a, b in zip(ours, theirs, strict=True))
        changed = sum(a is not None and not np.array_equal(a, c[0]) for a, c in zip(ours, cases, strict=True))
        warning = "" if agree else "  (feasibility differs!)"
        print(f"{k:>3} {ours_s * 1e6:>17.1f} {theirs_s * 1e6:>14.1f} {ours_s / theirs_s:>6.2f} "
              f"{changed / len(cases):>8.0%} {max(diffs):>9.1e}{warning}")  # fmt: skip


if __name__ == "__main__":
    main()

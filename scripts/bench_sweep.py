#!/usr/bin/env python3
"""What a sweep gains and costs: the flagship from RUNS random starts, one run after
another, against the same runs as a sweep on a local Dask cluster of 2 workers and of 1.

    python3 run.py python scripts/bench_sweep.py [--runs 20] [--workers 2]

One after another: :func:`choirbot.runner.run` called in a loop in this process, as a
user's script would. Then the same runs by :func:`choirbot.sweep.engine.run_sweep`
with ``--workers`` workers (the speed-up), and with one worker (what the sweep's own
machinery costs per run: its wall time less the runs' own, ``wall_time_s`` in their
rows; the cluster's start, sending each run out, planning it, its row, the table and
the plots). Machines here are shared and noisy, so the ratios, measured side
by side in one run, are the comparable numbers.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import yaml
from bench_formation import machine_speed

from choirbot.runner.api import run
from choirbot.runner.plan import FLAGSHIP
from choirbot.sweep.engine import run_sweep
from choirbot.sweep.spec import build_scenario, load_sweep
from choirbot.sweep.version import code_version


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="random starts of the flagship (seeds 1 to RUNS)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if args.workers < 2:
        parser.error("--workers: the sweep is measured beside one of a single worker: give 2 or more")
    print(f"machine speed: 10,000,000 iterations of a Python loop in {machine_speed():.2f} s", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = folder / "seeds.yaml"
        seeds = {"initial.perturbation.seed": {"range": [1, args.runs + 1]}}
        path.write_text(yaml.safe_dump({"scenario": str(FLAGSHIP), "options": {"duration": 60}, "vary": seeds}))
        sweep = load_sweep(path)
        started = time.monotonic()
        for r in sweep.runs(code_version(sweep.folder)):
            run(build_scenario(r.scenario, sweep.folder), out=folder / "alone" / r.key, **r.options)
        alone = time.monotonic() - started
        walls = {}
        for workers in (args.workers, 1):
            started = time.monotonic()
            result = run_sweep(sweep, out=folder / f"sweep-{workers}", workers=workers)
            walls[workers] = time.monotonic() - started
            if result.failed or len(result.rows) != args.runs:
                print(f"{workers} workers: {result.failed} failed of {len(result.rows)}", file=sys.stderr)
                return 1
        runs_wall = sum(r["wall_time_s"] for r in result.rows)
    n, w = args.runs, args.workers
    print(f"{n} flagship runs one after another: {alone:.1f} s ({alone / n:.2f} s a run)")
    print(f"the sweep, {w} workers: {walls[w]:.1f} s, x{alone / walls[w]:.2f} against one after another")
    print(f"the sweep, 1 worker: {walls[1]:.1f} s, x{alone / walls[1]:.2f}; the runs' own wall time in it "
          f"{runs_wall:.1f} s, so its machinery {(walls[1] - runs_wall) / n:.2f} s a run")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Start-up and real-time factor of large teams: ``large_team.yaml`` at N robots.

    python3 run.py python scripts/bench_large_team.py --robots 100 300 1000 [--layouts groups single]

For each N it runs ``choirbot_examples/scenarios/large_team.yaml`` with its grid resized
to N robots (as square as N allows), as a user does (``python3 run.py run FILE
--no-plots``), held past convergence (``--tol 1e-9``) for ``--duration`` sim seconds,
in each layout asked, and prints from its ``metrics.json`` the start-up (processes
started, nodes made, discovery) and the stepping's real-time factor, with the
10-million-loop time of the machine before and after (machines here differ several
times over in speed from hour to hour).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from bench_formation import machine_speed  # noqa: E402  (the benchmarks' one loop)


def grid(n: int) -> tuple[int, int]:
    """Rows and columns of N robots, as square as N allows."""
    rows = max(r for r in range(1, int(n**0.5) + 1) if n % r == 0)
    return rows, n // rows


def run_team(n: int, layout: str, duration: float, folder: Path) -> dict:
    doc = yaml.safe_load((ROOT / "choirbot_examples" / "scenarios" / "large_team.yaml").read_text())
    rows, cols = grid(n)
    doc["target"]["grid"].update(rows=rows, cols=cols)
    scenario = folder / f"team{n}.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    out = folder / f"run{n}-{layout}"
    argv = [sys.executable, str(ROOT / "run.py"), "run", str(scenario), "--no-plots", "--tol", "1e-9",
            "--duration", str(duration), "--out", str(out), "--startup-timeout", "900"]  # fmt: skip
    argv += ["--layout", "single"] if layout == "single" else []
    subprocess.run(argv, capture_output=True, timeout=3600)
    return json.loads((out / "metrics.json").read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--layouts", nargs="+", default=["groups"], choices=["groups", "single"])
    parser.add_argument("--duration", type=float, default=5.0, help="sim seconds of each run")
    args = parser.parse_args()
    print(f"10M-loop before: {machine_speed():.2f} s", flush=True)
    print("| N | layout | processes | start-up s | real-time factor | stepping wall s |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.robots:
            for layout in args.layouts:
                m = run_team(n, layout, args.duration, Path(tmp))
                perf = m.get("performance", {})
                print(f"| {n} | {m.get('layout')} | {m.get('processes')} | {m.get('startup_wall_time_s')} | "
                      f"{perf.get('real_time_factor')} | {perf.get('stepping_wall_time_s')} |", flush=True)  # fmt: skip
    print(f"10M-loop after: {machine_speed():.2f} s")


if __name__ == "__main__":
    main()

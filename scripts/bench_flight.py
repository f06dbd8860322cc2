#!/usr/bin/env python3
"""What a flying team costs: six Crazyflies, rigid-body physics at the rate the model
needs, beside the physics alone, and beside the same team as points (``--mode
kinematic``).

    python3 run.py python scripts/bench_flight.py [--scenario FILE] [--repeat R]

Runs the scenario as a user does (``python3 run.py run octahedron.yaml``: every node,
real DDS, lockstep), and reads its ``metrics.json``: sim and wall time of its stepping,
real-time factor, the physics rate, and the CPU cores the whole run kept busy. Then,
in this process right after it, steps the same world
(:class:`sim_bridge.quadrotor_world.QuadrotorWorld`, as many flyers, each hovering
under its on-board controller) for as many physics steps, with no ROS: the limit.
Then the same run in the kinematic world (flyers as points, a step per clock tick).
Machines here are shared and noisy, so the ratios, measured side by side, are the
comparable numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from choirbot.core.naming import agent_namespace
from choirbot.core.scenario import load_scenario
from choirbot.runner.laws import resolve_law
from choirbot.runner.parameters import node_parameters
from sim_bridge.quadrotor_world import QuadrotorWorld

ROOT = Path(__file__).resolve().parents[1]


def physics_rate(scenario_file: Path) -> float:
    """The physics rate the runner gives the scenario's simulator."""
    scenario = load_scenario(scenario_file)
    return node_parameters(scenario, resolve_law(scenario))["/simulator"]["physics_rate_hz"]


def the_run(scenario_file: Path, folder: Path, mode: str) -> dict:
    argv = [sys.executable, str(ROOT / "run.py"), "run", str(scenario_file), "--out", str(folder), "--no-plots",
            "--mode", mode]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True)
    if done.returncode != 0:
        print(done.stdout[-2000:], done.stderr[-2000:], sep="\n", file=sys.stderr)
    return json.loads((folder / "metrics.json").read_text())


def the_limit(scenario_file: Path, steps: int, rate_hz: float) -> float:
    """Wall seconds for ``steps`` physics steps of the scenario's flyers, hovering."""
    scenario = load_scenario(scenario_file)
    world = QuadrotorWorld(1 / rate_hz, scenario.model)
    for i, (x, y) in enumerate(scenario.initial_positions[:, :2]):
        world.add_robot(agent_namespace(i), float(x), float(y), 0.0)
        world.takeoff(agent_namespace(i), float(scenario.takeoff_heights[i]))
    start = time.perf_counter()
    world.step(steps)
    elapsed = time.perf_counter() - start
    world.close()
    return elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=Path, default=ROOT / "choirbot_examples" / "scenarios" / "octahedron.yaml")
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args()
    rate = physics_rate(args.scenario)
    n = load_scenario(args.scenario).n
    print(f"{'N':>3} {'world':>9} {'physics Hz':>10} {'sim s':>6} {'wall s':>7} {'real-time':>9} {'cores':>5} "
          f"{'physics alone s':>15} {'x physics':>9} {'x rigid':>7}")  # fmt: skip
    for k in range(args.repeat):
        with tempfile.TemporaryDirectory() as folder:
            rigid = the_run(args.scenario, Path(folder) / f"rigid{k}", "rigid")
            kinematic = the_run(args.scenario, Path(folder) / f"kinematic{k}", "kinematic")
        perf = rigid["performance"]
        steps = math.ceil(perf["sim_time_s"] * rate)
        limit = the_limit(args.scenario, steps, rate)
        wall = perf["stepping_wall_time_s"]
        print(f"{n:3d} {'rigid':>9} {rate:10.0f} {perf['sim_time_s']:6.1f} {wall:7.2f} {perf['real_time_factor']:9.2f} "
              f"{perf['cpu_s'] / rigid['wall_time_s']:5.2f} {limit:15.2f} {wall / limit:9.1f} {1.0:7.2f}")  # fmt: skip
        fast = kinematic["performance"]
        print(f"{n:3d} {'kinematic':>9} {'per tick':>10} {fast['sim_time_s']:6.1f} "
              f"{fast['stepping_wall_time_s']:7.2f} {fast['real_time_factor']:9.2f} "
              f"{fast['cpu_s'] / kinematic['wall_time_s']:5.2f} {'-':>15} {'-':>9} "
              f"{fast['real_time_factor'] / perf['real_time_factor']:7.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Benchmark formation runs of N = 6, 24, 100 robots against the numpy limit.

For each team it runs the real runner as a user does (``python3 run.py
formation``: the seed's hexagon for N = 6, a generated grid otherwise, default layout,
``--rtf max``), then, in this process right after it, integrates the same law on the
same unicycles in plain numpy for the same sim time
(:func:`choirbot.core.integrators.simulate_formation`). Machines here are shared and
noisy, so every figure is measured side by side in one invocation, and the ratio to
the numpy limit is the comparable number.

Machines differ several times over in speed, so it first times a fixed pure-Python
loop (:func:`machine_speed`) and prints it beside every table: the figures of
docs/speed.md come with that time, and a reader compares their machine's to it.

Prints a table (wall and sim time, start-up, command to prompt, real-time factor,
achieved guidance rate, messages per second, CPU, ratio to the limit) and writes
``bench.json`` and ``scaling.png``. Options add configurations, each taking turns with
the others: ``--layouts`` runs the flagship in each process layout (what the default
layout was chosen on), one group (``groups-1``: every hop inside the process a call)
among them; ``--layout`` gives the ``--robots`` teams another layout than ``single``
(``groups-2``: ``--groups 2``), and ``--mode dynamic`` puts them in the wheels world,
whose physics alone (the same robots stepped for as long, with no ROS) the table adds
beside the run; ``--heartbeats 0.1 3`` each writer heartbeat period in the
toolbox's Fast DDS profile (what 0.25 s was chosen on); ``--parameter-services``
with and without the nodes' parameter services; ``--observer`` with and without a
foreign process subscribed to every robot's odometry; ``--kernels`` with numpy's kernels
pinned to AVX2's (as every run's are: choirbot.runner.kernels) and with the CPU's own
(AVX-512's, where it has them); ``--plots`` with the run's plots and video and without
(``--no-plots``), and prints the ratio of the two's command to prompt. ``--profile`` profiles every
process (cProfile) and prints where the team process's time goes: physics, publish,
take, wait, executor, law, the rest.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np

from choirbot.controller.controller import DEADBAND_M_S
from choirbot.core.integrators import simulate_formation
from choirbot.core.naming import agent_namespace
from choirbot.core.scenario import Scenario, load_scenario
from choirbot.core.unicycle import create_si_to_uni_map
from choirbot.ros.node import PARAMETER_SERVICES_VARIABLE
from choirbot.ros.qos import FASTDDS_PROFILE, PROFILES_VARIABLE
from choirbot.ros.spin import PROFILE_VARIABLE
from choirbot.runner.kernels import NUMPY_VARIABLE

ROOT = Path(__file__).resolve().parents[1]
#: The flagship's layouts with ``--layouts``; ``groups-G`` is ``--groups G``.
PROCESS_LAYOUTS = ("single", "per-agent", "per-node")  # --layout's own
LAYOUTS = (*PROCESS_LAYOUTS, "groups-1")


def layout_args(layout: str) -> list[str]:
    """The runner's command line for a layout of :data:`LAYOUTS` (or ``groups-G``)."""
    return ["--groups", layout.removeprefix("groups-")] if layout.startswith("groups-") else ["--layout", layout]


#: The machine-speed reference: this many iterations of a plain Python loop.
SPEED_LOOP = 10_000_000


def machine_speed(repeats: int = 3) -> float:
    """Wall seconds of :data:`SPEED_LOOP` iterations of ``total += k * k`` (the best of
    ``repeats``): one core's speed at plain Python, what the toolbox's nodes spend most
    of their time on."""
    best = float("inf")
    for _ in range(repeats):
        started, total = time.perf_counter(), 0
        for k in range(SPEED_LOOP):
            total += k * k
        best = min(best, time.perf_counter() - started)
    return best


def heartbeat_profile(period_s: float, folder: Path) -> Path:
    """The toolbox's Fast DDS profile with another writer heartbeat period."""
    sec, nanosec = divmod(round(period_s * 1e9), 10**9)
    text, count = re.subn(
        r"<sec>\d+</sec>(\s*)<nanosec>\d+</nanosec>",
        rf"<sec>{sec}</sec>\g<1><nanosec>{nanosec}</nanosec>",
        FASTDDS_PROFILE.read_text(),
    )
    assert count == 1, f"{FASTDDS_PROFILE} no longer has one heartbeat period"
    path = folder / f"fastdds-heartbeat-{period_s:g}s.xml"
    path.write_text(text)
    return path


def run_team(n: int, folder: Path, layout: str, env: dict[str, str], observer: bool = False,
             auth: bool = True, plots: bool = True, mode: str | None = None) -> dict:  # fmt: skip
    """One orchestrated run as a user starts it (``python3 run.py formation``; ``env``
    added to its environment), with ``observer``: a foreign process on its domain
    subscribed to every robot's odometry and /clock meanwhile; its metrics
    (``metrics.json``), its exit code and its wall time from the command to the prompt."""
    team = [] if n == 6 else ["--robots", str(n)]  # N = 6 is the flagship itself
    argv = [sys.executable, str(ROOT / "run.py"), "formation", "--out", str(folder), *layout_args(layout), *team]
    argv += ([] if auth else ["--no-auth"]) + ([] if plots else ["--no-plots"]) + (["--mode", mode] if mode else [])
    started = time.monotonic()
    run = subprocess.Popen(
        [*argv, "--startup-timeout", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, **env},
    )  # fmt: skip
    watcher = start_observer(folder, n, run) if observer else None
    stdout, stderr = run.communicate()
    total = time.monotonic() - started
    if watcher is not None:
        watcher.terminate()
        watcher.communicate(timeout=30)
    metrics = json.loads((folder / "metrics.json").read_text())
    metrics["exit_code"], metrics["command_to_prompt_s"] = run.returncode, total
    if run.returncode != 0:
        print(stdout[-2000:], stderr[-2000:], sep="\n", file=sys.stderr)
    return metrics


#: A foreign observer, as ``ros2 topic echo`` on each topic would be: rclpy's stock
#: executor, every message deserialized; the odometry topics are its arguments.
OBSERVER = """
import sys, rclpy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from rclpy.executors import ExternalShutdownException
rclpy.init()
node = rclpy.create_node("foreign_observer")
for topic in sys.argv[1:]:
    node.create_subscription(Odometry, topic, lambda msg: None, 10)
node.create_subscription(Clock, "/clock", lambda msg: None, 10)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""


def start_observer(folder: Path, n: int, run: subprocess.Popen) -> subprocess.Popen:
    """The observer, on the run's domain (from its ``ros_env.json``, once written)."""
    from choirbot.runner.isolation import ROS_ENV_FILE

    env_file = folder / ROS_ENV_FILE
    while not env_file.exists() and run.poll() is None:
        time.sleep(0.05)
    env = {**os.environ, **json.loads(env_file.read_text())} if env_file.exists() else dict(os.environ)
    topics = [f"/{agent_namespace(i)}/odom" for i in range(n)]
    return subprocess.Popen([sys.executable, "-c", OBSERVER, *topics], env=env)


def numpy_limit(scenario: Scenario, sim_time_s: float, repeats: int = 3) -> tuple[float, np.ndarray]:
    """Wall time of the numpy closed loop over ``sim_time_s`` (the best of ``repeats``:
    one integration varied twofold from run to run here), and its final positions."""
    poses = np.column_stack([scenario.initial_positions[:, :2], scenario.initial_yaws])
    best = np.inf
    for _ in range(repeats):
        started = time.perf_counter()
        out = simulate_formation(
            poses,
            scenario.parameter("weights"),
            scenario.guidance.parameters["gain"],
            create_si_to_uni_map(deadband=DEADBAND_M_S),  # as the controller nodes map
            duration_sec=sim_time_s,
            control_period_sec=1.0 / scenario.rate_hz,
        )
        best = min(best, time.perf_counter() - started)
    return best, out[-1, :, :2]


def physics_alone(scenario: Scenario, sim_time_s: float) -> float | None:
    """Wall seconds of the wheels world (``dynamic``) stepping the scenario's robots
    for ``sim_time_s`` at the simulator's physics rate, every robot driven forward and
    turning, with no ROS: the limit of a wheeled run. None for other modes."""
    if scenario.simulator_mode != "dynamic":
        return None
    from choirbot.runner.laws import resolve_law
    from choirbot.runner.parameters import node_parameters
    from sim_bridge.world import DiffDriveWorld

    rate = node_parameters(scenario, resolve_law(scenario))["/simulator"]["physics_rate_hz"]
    world = DiffDriveWorld(1.0 / rate, scenario.model)
    for i, ((x, y), yaw) in enumerate(zip(scenario.initial_positions[:, :2], scenario.initial_yaws, strict=True)):
        world.add_robot(agent_namespace(i), float(x), float(y), float(yaw))
        world.set_command(agent_namespace(i), 0.1, 0.2)
    started = time.perf_counter()
    world.step(round(sim_time_s * rate))
    elapsed = time.perf_counter() - started
    world.close()
    return elapsed


def measure(
    n: int,
    folder: Path,
    layout: str = "single",
    heartbeat_s: float | None = None,
    services: bool | None = None,
    observer: bool = False,
    profile: bool = False,
    auth: bool = True,
    pinned: bool = True,
    plots: bool = True,
    mode: str | None = None,
) -> dict:
    """One configuration's row; ``services`` None: parameter services as the runner
    decides them (on, but for teams of more than 24 robots); ``pinned``: numpy's AVX2
    kernels (the runner's default), else every kernel numpy finds for the CPU."""
    folder.mkdir(parents=True, exist_ok=True)
    env = {} if services is None else {PARAMETER_SERVICES_VARIABLE: "1" if services else "0"}
    if not pinned:
        env[NUMPY_VARIABLE] = ""  # set (the user's, so the runner keeps it): nothing left out
    if profile:
        (folder / "profiles").mkdir(exist_ok=True)
        env[PROFILE_VARIABLE] = str(folder / "profiles" / "process")
    if heartbeat_s is not None:
        env[PROFILES_VARIABLE] = str(heartbeat_profile(heartbeat_s, folder))
    m = run_team(n, folder, layout, env, observer, auth, plots, mode)
    perf = m["performance"]
    scenario = load_scenario(folder / "scenario.yaml")
    limit_s, limit_final = numpy_limit(scenario, perf["sim_time_s"])
    final = np.array(m["final_positions_m"])
    physics_s = physics_alone(scenario, perf["sim_time_s"])
    return {
        "N": n,
        "layout": layout,
        "heartbeat_s": heartbeat_s,
        "parameter_services": services,
        "observer": observer,
        "auth": auth,
        "kernels": "AVX2" if pinned else "the CPU's",
        "plots": plots,
        "processes": m.get("processes"),
        "scenario": m["scenario"],
        "simulator_mode": scenario.simulator_mode,
        "guidance_rate_nominal_hz": scenario.rate_hz,
        "converged": m.get("converged", False) and m["exit_code"] == 0,
        "convergence_time_s": m.get("convergence_time_s"),
        "startup_wall_s": m.get("startup_wall_time_s"),
        "run_wall_s": m["wall_time_s"],
        "command_to_prompt_s": round(m["command_to_prompt_s"], 2),
        **perf,
        "cpu_cores": round(perf["cpu_s"] / m["wall_time_s"], 2),
        "numpy_limit_wall_s": round(limit_s, 4),
        "ratio_to_numpy_limit": round(perf["stepping_wall_time_s"] / limit_s, 1),
        "physics_alone_s": None if physics_s is None else round(physics_s, 3),
        "ratio_to_physics": None if physics_s is None else round(perf["stepping_wall_time_s"] / physics_s, 1),
        # Kinematic runs integrate exactly what the limit integrates; dynamic ones add wheels.
        "max_deviation_from_limit_m": float(np.abs(final - limit_final).max()),
        "profile": step_shares(folder / "profiles") if profile else None,
    }


#: Where a profiled step's time goes, by what cProfile names (functions' own time,
#: but for the law: its whole call).
SHARES = {
    "physics": lambda file, name: "pybullet." in name,
    "publish": lambda file, name: (file.endswith("rclpy/publisher.py") and name == "publish")
    or name.endswith(("_rclpy_pybind11.publish>", "_rclpy_pybind11.publish_raw>")),
    "take": lambda file, name: "take_message" in name or "take_request" in name,
    "wait": lambda file, name: name == "<built-in method rclpy._rclpy_pybind11.wait>",
    "executor": lambda file, name: file.endswith("choirbot/ros/executor.py")
    or any(k in name for k in ("add_subscription", "add_timer", "add_service", "add_client", "add_guard",
                                "clear_entities", "get_ready_entities", "is_timer_ready", "call_timer")),
}  # fmt: skip
LAW = ("evaluate_velocity", "one")  # the guidance law, the controller's unicycle map


def step_shares(folder: Path) -> dict[str, float]:
    """Shares of the busiest process's profiled spinning (its team of nodes): physics,
    publish, take, wait (blocked, or rcl's own scan), executor (wait-set building,
    dispatch), law (the guidance law and the unicycle map), and the rest (the nodes'
    own Python: pose, communicator, bookkeeping). cProfile slows Python code more than
    C calls, so the rest and the law are overstated against the C parts."""
    import pstats

    profiles = sorted(folder.glob("*.prof"))
    if not profiles:
        raise SystemExit(f"no profiles in {folder}: did the run's processes stop cleanly?")
    stats = max((pstats.Stats(str(p)) for p in profiles), key=lambda s: s.total_tt)
    total = stats.total_tt
    shares = dict.fromkeys([*SHARES, "law"], 0.0)
    for (file, _, name), (_, _, own, cumulative, _) in stats.stats.items():
        kind = next((k for k, match in SHARES.items() if match(file, name)), None)
        if kind is not None:
            shares[kind] += own
        elif name in LAW and file.startswith(str(ROOT)):
            shares["law"] += cumulative
    shares["rest"] = total - sum(shares.values())
    return {k: round(v / total, 3) for k, v in shares.items()}


COLUMNS = (
    ("N", "N", "{}"),
    ("layout", "layout", "{}"),
    ("procs", "processes", "{}"),
    ("heartbeat s", "heartbeat_s", "{:g}"),
    ("params", "parameter_services", "{}"),
    ("observer", "observer", "{}"),
    ("auth", "auth", "{}"),
    ("kernels", "kernels", "{}"),
    ("plots", "plots", "{}"),
    ("mode", "simulator_mode", "{}"),
    ("conv", "converged", "{}"),
    ("sim s", "sim_time_s", "{:.1f}"),
    ("wall s", "stepping_wall_time_s", "{:.1f}"),
    ("start-up s", "startup_wall_s", "{:.1f}"),
    ("prompt s", "command_to_prompt_s", "{:.1f}"),
    ("RTF", "real_time_factor", "{:.2f}"),
    ("guidance Hz", "guidance_rate_hz", "{:.1f}"),
    ("msgs/s", "messages_per_wall_s", "{:.0f}"),
    ("CPU cores", "cpu_cores", "{:.2f}"),
    ("numpy s", "numpy_limit_wall_s", "{:.3f}"),
    ("x limit", "ratio_to_numpy_limit", "{:.0f}"),
    ("physics s", "physics_alone_s", "{:.2f}"),
    ("x physics", "ratio_to_physics", "{:.1f}"),
    ("vs limit m", "max_deviation_from_limit_m", "{:.2g}"),
)


def table(rows: list[dict]) -> str:
    cells = [[name for name, _, _ in COLUMNS]]
    cells += [[fmt.format(row[key]) if row[key] is not None else "-" for _, key, fmt in COLUMNS] for row in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(COLUMNS))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells)


def plots_ratios(rows: list[dict]) -> str:
    """Each configuration's median command to prompt with its plots and video over the
    median without, measured in turns in this one invocation."""
    lines = ["command to prompt with plots and video / without (medians):"]
    for key in sorted({tuple((k, v) for k, v in r.items() if k in VARIED) for r in rows}, key=str):
        same = [r for r in rows if all(r[k] == v for k, v in key)]
        with_plots = [r["command_to_prompt_s"] for r in same if r["plots"]]
        without = [r["command_to_prompt_s"] for r in same if not r["plots"]]
        if with_plots and without:
            a, b = float(np.median(with_plots)), float(np.median(without))
            lines.append(f"  {dict(key)}: {a:.2f} s / {b:.2f} s = {a / b:.2f}")
    return "\n".join(lines)


#: What tells one configuration from another, plots aside.
VARIED = ("N", "layout", "heartbeat_s", "parameter_services", "observer", "auth", "kernels")


def plot(rows: list[dict], path: Path) -> None:
    """Medians over repeats, per team size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = sorted({r["N"] for r in rows})

    def median(key, per_sim_second=False):
        return [
            float(np.median([r[key] / (r["sim_time_s"] if per_sim_second else 1) for r in rows if r["N"] == k]))
            for k in n
        ]

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    left.loglog(n, median("stepping_wall_time_s", True), "o-", label="ROS 2 run")
    left.loglog(n, median("numpy_limit_wall_s", True), "s--", label="numpy limit")
    left.set(xlabel="robots N", ylabel="wall seconds per sim second", title="cost of a sim second")
    left.legend()
    rtf = median("real_time_factor")
    right.semilogx(n, rtf, "o-")
    for k, value in zip(n, rtf, strict=True):
        r = next(r for r in rows if r["N"] == k)
        right.annotate(f" {r['guidance_rate_nominal_hz']:g} Hz, {r['simulator_mode']}", (k, value))
    right.axhline(1.0, color="grey", lw=0.8)
    right.set(xlabel="robots N", ylabel="real-time factor", title="speed of the ROS 2 run (--rtf max)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[6, 24, 100], metavar="N", help="team sizes")
    parser.add_argument("--layouts", action="store_true", help="the flagship in every layout instead")
    parser.add_argument("--layout", default="single", help="the --robots teams' layout: single (default), "
                        "per-agent, per-node, or groups-G (--groups G)")  # fmt: skip
    parser.add_argument("--mode", choices=("dynamic", "kinematic"), help="the simulator mode (default: by N); "
                        "a dynamic run also steps the wheels world alone, its physics' limit")  # fmt: skip
    parser.add_argument(
        "--heartbeats", type=float, nargs="+", metavar="S", help="writer heartbeat periods to compare (s)"
    )
    parser.add_argument(
        "--parameter-services", action="store_true", help="every configuration with and without parameter services"
    )
    parser.add_argument(
        "--observer", action="store_true", help="every configuration also with a foreign odometry subscriber"
    )
    parser.add_argument("--auth", action="store_true", help="every configuration with and without --no-auth")
    parser.add_argument("--kernels", action="store_true", help="every configuration with numpy's AVX2 kernels "
                        "(the runner's) and with the CPU's own")  # fmt: skip
    parser.add_argument("--plots", action="store_true", help="every configuration with its plots and video (as "
                        "runs are by default) and without (--no-plots): what they cost")  # fmt: skip
    parser.add_argument("--profile", action="store_true", help="profile every run: where a step's time goes")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each configuration, interleaved")
    parser.add_argument("--out", type=Path, help="folder (default results/bench-<time>)")
    args = parser.parse_args(argv)
    if args.heartbeats and min(args.heartbeats) <= 0:
        parser.error(f"--heartbeats must be positive periods in seconds, got {args.heartbeats}")
    out = args.out or Path("results") / datetime.now().strftime("bench-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    if args.layout not in PROCESS_LAYOUTS and not re.fullmatch(r"groups-[1-9]\d*", args.layout):
        names = ", ".join(PROCESS_LAYOUTS)
        parser.error(f"--layout: one of {names} or groups-G (G a whole number), got {args.layout!r}")
    configs = [(6, layout) for layout in LAYOUTS] if args.layouts else [(n, args.layout) for n in args.robots]
    speed = machine_speed()
    print(f"machine speed: {SPEED_LOOP:,} iterations of a Python loop in {speed:.2f} s", flush=True)
    rows = []
    variants = list(itertools.product(
        args.heartbeats or [None],
        (True, False) if args.parameter_services else (None,),
        (False, True) if args.observer else (False,),
        (True, False) if args.auth else (True,),
        (True, False) if args.kernels else (True,),
        (True, False) if args.plots else (True,),
    ))  # fmt: skip
    for k in range(args.repeat):
        for (n, layout), (heartbeat, services, observer, auth, pinned, plots) in itertools.product(configs, variants):
            tag = layout if heartbeat is None else f"{layout}-heartbeat-{heartbeat:g}s"
            tag += ("-no-parameter-services" if services is False else "") + ("-observed" if observer else "")
            tag += ("" if auth else "-no-auth") + ("" if pinned else "-own-kernels") + ("" if plots else "-no-plots")
            print(f"N = {n}, {tag} ...", flush=True)
            folder = out / f"N{n}-{tag}-{k}"
            rows.append(measure(n, folder, layout, heartbeat, services, observer, args.profile, auth, pinned, plots,
                                args.mode))  # fmt: skip
    print(table(rows))
    if args.plots:
        print(plots_ratios(rows))
    print(f"machine speed: {SPEED_LOOP:,} iterations of a Python loop in {speed:.2f} s (before), "
          f"{machine_speed():.2f} s (after)")  # fmt: skip
    if args.profile:
        print("\nwhere a step's time goes (shares of the team process's profiled spinning):")
        for row in rows:
            print(f"N = {row['N']:4}: " + ", ".join(f"{k} {v:.0%}" for k, v in row["profile"].items()))
    (out / "bench.json").write_text(json.dumps({"machine_speed_s": speed, "runs": rows}, indent=2) + "\n")
    options = ("layouts", "heartbeats", "parameter_services", "observer", "auth", "kernels", "plots")
    varied = [getattr(args, option) for option in options]
    scaling = not any(varied)  # the plot is of team sizes alone
    if scaling:
        plot(rows, out / "scaling.png")
    print(f"results: {out}/bench.json" + (f", {out}/scaling.png" if scaling else ""))
    return 0 if all(r["converged"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())

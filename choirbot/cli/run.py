"""``choirbot run SCENARIO`` and ``run_formation.py``: the runner (:func:`choirbot.runner.run`)
on the command line. Parses the options, prints the run's events and its summary, and
gives the exit code: 0 when the run converged (or, for a law that names no convergence
metric, ran its whole duration), 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import fields
from pathlib import Path

from choirbot.core.metrics import Convergence
from choirbot.core.scenario import Scenario, team_scenario
from choirbot.errors import ChoirbotError
from choirbot.runner.api import RunResult, run
from choirbot.runner.events import RunEvent
from choirbot.runner.options import LAYOUTS, OptionError, RunOptions, agent_ids
from choirbot.runner.plan import FLAGSHIP

DESCRIPTION = "Run a scenario end to end, in place of ``ros2 launch``: ``choirbot run SCENARIO``."
FOXGLOVE_PORT = 8765  # Foxglove's own default


def parser(flagship: bool) -> argparse.ArgumentParser:
    """The options of a run. ``flagship``: ``run_formation.py``'s, where the scenario is
    an option (the seed's hexagon by default) or a generated team (``--robots N``);
    otherwise (``choirbot run``) the scenario file comes first."""
    p = argparse.ArgumentParser(prog="run_formation.py" if flagship else "choirbot run", description=DESCRIPTION)
    if flagship:
        team = p.add_mutually_exclusive_group()
        team.add_argument("--scenario", type=Path, default=FLAGSHIP, help="scenario file (default: the seed)")
        team.add_argument(
            "--robots", type=int, metavar="N", help="a generated team of N robots (grid target, rigid graph) instead"
        )
    else:
        p.add_argument("scenario", type=Path, help="scenario file (YAML)")
    p.add_argument("--layout", choices=LAYOUTS, help="how nodes map onto processes (default single)")
    p.add_argument("--groups", type=int, metavar="G",
                   help="layout groups: G processes, each a block of agents exchanging in memory")  # fmt: skip
    p.add_argument("--expose", type=agent_ids, metavar="IDS",
                   help="a large team's robots whose odometry and commands also go on their own topics "
                        "(comma-separated agent ids; scenario's expose)")  # fmt: skip
    p.add_argument("--L", type=float, help="hexagon side (m) of a hexagon target; the seed's is 3.0")
    p.add_argument("--seed", type=int, help="seed of the start perturbation; the seed's is 1")
    p.add_argument("--tol", type=float, help="convergence tolerance of the law's metric (m); scenario's or law's")
    p.add_argument("--hold", type=float, help="sim seconds the metric must stay under --tol (scenario's or law's)")
    p.add_argument("--duration", type=float, help="give up after this many sim seconds (scenario's)")
    p.add_argument("--rate", type=float, metavar="HZ", help="guidance rate (scenario's)")
    p.add_argument(
        "--mode",
        help="simulator world: one of the robot model's (dynamic, kinematic, integrator, rigid...; scenario's)",
    )
    p.add_argument(
        "--safety",
        choices=("on", "off"),
        help="each robot's safety filter: on (the scenario's, or the defaults) or off (scenario's: its 'safety')",
    )
    p.add_argument(
        "--rtf",
        metavar="max|X",
        help="pace: 'max' (default; 1 with --gui or --foxglove) steps as fast as the slowest node allows; "
        "X caps it at X sim s per wall s",
    )
    p.add_argument("--out", type=Path, default=None, help="results folder (default results/<scenario>-<time>)")
    p.add_argument("--startup-timeout", type=float, default=RunOptions.startup_timeout,
                   help="wall seconds allowed for start-up")  # fmt: skip
    p.add_argument(
        "--external-agents",
        action="store_true",
        help="start no agent: wait for agents started elsewhere (choirbot_agent --scenario F --id I)",
    )
    p.add_argument("--record", type=Path, metavar="FILE.mcap", help="record every agent topic and /clock")
    p.add_argument("--keep-going", action="store_true", help="report a crashed agent and go on with the rest")
    p.add_argument("--no-plots", dest="plots", action="store_false", help="no PNGs and no video (metrics only)")
    p.add_argument("--no-auth", dest="auth", action="store_false",
                   help="the team's messages unsigned, unchecked (docs/faults.md; never in a rehearsal)")  # fmt: skip
    p.add_argument(
        "--rehearsal",
        action="store_true",
        help="as a real deployment: real-time simulator of real TurtleBot3s, agents on timers in their own "
        "processes, motion capture as their pose source, a watchdog on every robot",
    )
    views = p.add_argument_group("watching the run (docs/watching.md)")
    views.add_argument("--gui", action="store_true", help="the pybullet window, in real time unless --rtf says")
    views.add_argument(
        "--foxglove",
        type=int,
        nargs="?",
        const=FOXGLOVE_PORT,
        metavar="PORT",
        help=f"a live Foxglove WebSocket server on localhost (default port {FOXGLOVE_PORT}), in real time "
        "unless --rtf says",
    )
    views.add_argument("--foxglove-wait", action="store_true", help="start stepping once a Foxglove client watches")
    faults = p.add_argument_group("fault injection")
    faults.add_argument(
        "--kill-agent",
        type=int,
        metavar="ID",
        help="kill this agent during the run: SIGKILL its processes, or (layout single) destroy its nodes",
    )
    faults.add_argument(
        "--stop-agent",
        type=int,
        metavar="ID",
        help="stop this agent's processes (SIGSTOP; in layout single the team's) and resume them after --stop-for",
    )
    faults.add_argument("--stop-for", type=float, default=RunOptions.stop_for, metavar="S",
                        help=f"... for S s of wall time (default {RunOptions.stop_for:g})")  # fmt: skip
    faults.add_argument("--kill-simulator", action="store_true", help="kill the simulator's process (SIGKILL)")
    faults.add_argument("--at", type=float, default=RunOptions.at, metavar="T",
                        help=f"... at T s of sim time (default {RunOptions.at:g})")  # fmt: skip
    return p


def main(argv: list[str] | None = None, *, flagship: bool = False) -> int:
    """Run a scenario (see :func:`parser` for ``flagship``); return the exit code."""
    p = parser(flagship)
    args = p.parse_args(argv)
    options = {f.name: getattr(args, f.name) for f in fields(RunOptions)}
    try:  # the options' own checks (run makes them again, from the same values), reported as argparse's
        RunOptions(**options)
    except OptionError as exc:
        p.error(str(exc))
    printer = Printer()
    try:
        scenario = args.scenario if not flagship or args.robots is None else robots_scenario(args.robots, options)
        result = run(scenario, out=args.out, name="formation" if flagship else None, on_event=printer,
                     handle_signals=True, progress_period_s=0.2 if printer.live else 1.0, exit_when_stuck=True,
                     **options)  # fmt: skip
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before the run took its signals over: nothing was started
        print("interrupted", file=sys.stderr)
        return 1
    printer.summary(result)
    code = 0 if result.succeeded else 1
    if result.metrics.get("runner_teardown_stuck"):  # a thread stuck in Fast DDS would hold the exit up too
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def robots_scenario(n: int, options: dict) -> Scenario:
    """``--robots N``: a generated team, its start drawn with ``--seed`` (taken from ``options``)."""
    if options["L"] is not None:
        raise OptionError("--L is the hexagon's side: it does not apply to --robots")
    seed = options.pop("seed")
    return team_scenario(n, seed=1 if seed is None else seed)


class Printer:
    """A run's events on the console: progress as one line redrawn in place on a
    terminal, a line a second in a log."""

    def __init__(self) -> None:
        self.live = sys.stdout.isatty()
        self._drawn = False  # a progress line is on the terminal, unfinished

    def __call__(self, event: RunEvent) -> None:
        if event.kind == "progress":
            self.progress(event)
            return
        if self._drawn:
            print()  # end the progress line
            self._drawn = False
        if event.kind == "warning":
            print(event.message, file=sys.stderr)
        elif event.kind == "ended" and event.data["outcome"] == "interrupted":
            print(f"{event.message}: stopping every process", file=sys.stderr)
        elif event.kind == "ended" and event.data["outcome"] == "failed":
            print(f"error: {event.message}", file=sys.stderr)
        else:
            print(event.message, flush=True)

    def progress(self, event: RunEvent) -> None:
        if not self.live:
            print(f"  {event.message}", flush=True)
            return
        d = event.data
        done = min(int(20 * d["t"] / d["duration"]), 20)
        print(f"\r[{'#' * done}{'.' * (20 - done)}] {event.message}", end="", flush=True)
        self._drawn = True

    def summary(self, result: RunResult) -> None:
        metrics = result.metrics
        if metrics.get("samples"):
            print(summary_line(metrics, result.plan.convergence))
        if metrics.get("fault"):
            print(fault_line(metrics["fault"]))
        print(
            f"results: {result.folder}" + (" (incomplete: see the error above)" if "results_error" in metrics else "")
        )


def summary_line(metrics: dict, c: Convergence | None) -> str:
    """The run's figures in one line: the law's final metric, distances, contacts, safety filters, times."""
    parts = [] if c is None else [f"final {c.name} {metrics[f'final_{c.key}']:.4f} m"]
    parts.append(f"min distance {metrics['min_pairwise_distance_m']:.3f} m")
    safety = metrics["safety"]
    parts.append(f"contacts {safety['contacts'].get('steps', 0)} steps")
    if "filter" in safety:
        f = safety["filter"]
        parts.append(f"safety filter changed {f['changed']} commands ({f['deadlocks']} deadlocks)")
    held = [f"{ns} {n} ({why})" for ns, r in metrics.get("held_steps", {}).items() for why, n in r["held"].items()]
    if held:
        parts.append(f"held rounds: {', '.join(held[:4])}{', ...' if len(held) > 4 else ''}")
    dropped = metrics.get("team_traffic", {}).get("rejected_by_reason", {})
    if dropped:
        parts.append(f"team messages dropped: {sum(dropped.values())} "
                     f"({', '.join(f'{why} {n}' for why, n in sorted(dropped.items()))})")  # fmt: skip
    if "final_shape_error_procrustes_m" in metrics:
        parts.append(f"shape error (Procrustes) {metrics['final_shape_error_procrustes_m']:.4f} m")
    parts.append(f"sim {metrics['sim_time_s']:.1f} s, wall {metrics['wall_time_s']:.1f} s")
    return ", ".join(parts)


def fault_line(fault: dict) -> str:
    """The fault report (``metrics.json``'s ``fault``) in one line."""
    if fault.get("killed") == "simulator":
        return f"fault report: the simulator's process ({fault['process']}) killed at t = {fault['at_s']:.2f} s"

    def neighbour(ns: str, r: dict) -> str:
        if "final_speed_mps" in r:
            return f"{ns} braked to {r['final_speed_mps']:.3f} m/s"
        return f"{ns} after {r['held_after_s']} s" if r["held"] else f"{ns} DID NOT"

    key = "killed" if "killed" in fault else "stopped"
    if key == "stopped":
        what = (f"{fault['stopped']} stopped ({', '.join(fault['processes'])}) for {fault['for_s']:g} s of wall "
                f"time at t = {fault['at_s']:.2f} s, while {fault['sim_s_while_stopped']:g} s of sim time "
                "passed")  # fmt: skip
    else:
        held = ", ".join(neighbour(ns, r) for ns, r in fault["neighbors"].items())
        going = ", ".join(ns for ns, r in fault["others"].items() if r["kept_going"])
        what = (f"{fault['killed']} killed at t = {fault['at_s']:.2f} s; its neighbours held: {held}; "
                f"kept going: {going or 'nobody'}")  # fmt: skip
    rest = fault.get(f"{key}_robot_at_rest_after_s")
    rest_text = f"{'never' if rest is None else f'after {rest} s'} at rest" + (
        " while stopped" if key == "stopped" else ""
    )
    return (
        f"fault report: {what}; {fault[key]}'s robot final speed {fault[f'{key}_robot_final_speed_mps']:.3f} m/s, "
        f"{rest_text}"
    )

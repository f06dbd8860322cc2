"""``scripts/soak.py``: run a soak and write its report (docs/faults.md#the-soak).

    python3 run.py python scripts/soak.py --runs 500 --seed 1 --busy 2

First every scenario's idle ``single`` run (the reference), then the runs the seed
draws, one after another, beside ``--busy`` busy loops; each judged as it ends, and a
line printed. The report (``report.json``, ``report.md`` in ``--out``) counts the runs,
the faults by kind, and gives every failure with the command that runs it again.
Exit code 0 when every run passed, 1 otherwise, 2 for bad input.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from importlib import resources
from pathlib import Path

from choirbot.errors import ChoirbotError
from choirbot.soak.draw import FULL_DISK, READ_ONLY_DISK, ScenarioFacts, SoakRun, draw_run
from choirbot.soak.execute import Outcome, can_mount, execute
from choirbot.soak.judge import Verdict, judge

SCENARIOS = Path(str(resources.files("choirbot_examples") / "scenarios"))
#: A run's bound: this, plus so many times its scenario's idle run's wall time.
BOUND_S, BOUND_TIMES = 90.0, 10.0


def scenario_facts(path: Path) -> ScenarioFacts:
    from choirbot.runner.options import OptionError, RunOptions
    from choirbot.runner.plan import make_plan

    plan = make_plan(path, RunOptions())
    try:
        make_plan(path, RunOptions(rehearsal=True))
        rehearsal = True
    except OptionError:
        rehearsal = False
    return ScenarioFacts(path.resolve(), tuple(plan.scenario.robots), rehearsal)


def machine_speed_s() -> float:
    """The wall time of a plain loop of 10 million iterations (machines here differ 2-5 times)."""
    start = time.perf_counter()
    total = 0
    for k in range(10_000_000):
        total += k * k
    return round(time.perf_counter() - start, 3)


@contextmanager
def busy_loops(n: int) -> Iterator[None]:
    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for loop in loops:
            loop.kill()
            loop.wait()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="soak.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=500, help="runs drawn (default 500)")
    p.add_argument("--seed", type=int, default=1, help="the seed every run is drawn from (default 1)")
    p.add_argument("--busy", type=int, default=2, help="busy loops beside the runs (default 2)")
    p.add_argument("--duration", type=float, default=4.0, help="sim seconds of every run (default 4)")
    p.add_argument("--scenarios", type=Path, nargs="+", help="scenario files (default: every shipped one)")
    p.add_argument("--only", type=int, nargs="+", metavar="K", help="run only these of the seed's runs")
    p.add_argument("--out", type=Path, default=Path("results/soak"), help="the soak's folder (default results/soak)")
    p.add_argument(
        "--judge-sweep",
        type=Path,
        metavar="FOLDER",
        help="judge a soak run on Dask instead (choirbot sweep choirbot_examples/sweeps/soak.yaml)",
    )
    args = p.parse_args(argv)
    if args.judge_sweep is not None:
        return judged_sweep(args.judge_sweep)
    if args.runs < 1 or args.busy < 0 or not args.duration > 0:
        p.error("--runs must be at least 1, --busy at least 0, --duration positive")
    paths = args.scenarios or sorted(SCENARIOS.glob("*.yaml"))
    try:
        facts = [scenario_facts(path) for path in paths]
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    indices = args.only if args.only else range(args.runs)
    runs = [draw_run(args.seed, k, facts, args.duration) for k in indices]
    report = soak(runs, args, [f.path for f in facts])
    print(f"{report['passed']} of {report['runs']} runs passed; report: {args.out / 'report.md'}")
    return 0 if report["passed"] == report["runs"] else 1


def judged_sweep(folder: Path) -> int:
    """``--judge-sweep``: a line a run, then the count; exit code 0 when every run passed."""
    from choirbot.soak.sweep import judge_sweep

    try:
        verdicts = judge_sweep(folder)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for name, problems in verdicts:
        print(f"{name}: {'passed' if not problems else 'FAILED: ' + '; '.join(problems)}")
    passed = sum(not problems for _, problems in verdicts)
    print(f"{passed} of {len(verdicts)} runs passed")
    return 0 if passed == len(verdicts) else 1


def soak(runs: list[SoakRun], args: argparse.Namespace, scenarios: list[Path]) -> dict:
    """Run, judge and report ``runs``."""
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    speed_before, started = machine_speed_s(), time.monotonic()
    why_not = can_mount() if any(r.fault in (FULL_DISK, READ_ONLY_DISK) for r in runs) else ""
    references: dict[Path, Outcome] = {}
    for path in sorted({r.scenario for r in runs}):
        idle = SoakRun(-1, args.seed, path, "single", "none", args.duration)
        references[path] = ref = execute(idle, out / "references", idle_wall_s=0.0, bound_s=BOUND_S * 4)
        print(f"reference {path.stem}: exit code {ref.exit_code}, {ref.wall_s:.1f} s", flush=True)
    results: list[tuple[SoakRun, Outcome | None, Verdict]] = []
    stale: dict[Path, int] = {}  # key folders of killed runners, until a later run removes them
    with busy_loops(args.busy):
        for k, run in enumerate(runs, start=1):
            if why_not and run.fault in (FULL_DISK, READ_ONLY_DISK):
                results.append((run, None, Verdict(notes=[f"not run: {why_not}"], effective_fault=run.fault)))
                continue
            ref = references[run.scenario]
            bound = BOUND_S + BOUND_TIMES * ref.wall_s
            outcome = execute(run, out / "runs", idle_wall_s=ref.wall_s, bound_s=bound)
            verdict = judge(outcome, ref, bound)
            if run.kills_runner:
                stale.update(dict.fromkeys(outcome.keys, len(results)))
            elif outcome.exit_code in (0, 1):  # a run that got going swept the stale keys: none may be left
                for folder in [f for f in stale if f.exists()]:
                    results[stale[folder]][2].problems.append(f"its team key {folder} outlived the next run")
                stale.clear()
            results.append((run, outcome, verdict))
            status = "passed" if verdict.passed else "FAILED: " + "; ".join(verdict.problems)
            print(f"[{k}/{len(runs)}] {run.name} ({outcome.wall_s:.1f} s): {status}", flush=True)
    report = summary(results, args, scenarios, speed_before, time.monotonic() - started)
    (out / "report.json").write_text(json.dumps(report, indent=2, default=str) + "\n")
    (out / "report.md").write_text(markdown(report))
    return report


def summary(results: list[tuple[SoakRun, Outcome | None, Verdict]], args: argparse.Namespace,
            scenarios: list[Path], speed_before: float, wall_s: float) -> dict:  # fmt: skip
    ran = [(r, o, v) for r, o, v in results if o is not None]
    walls = [o.wall_s for _, o, _ in ran]
    failures = [{"run": r.name, "problems": v.problems, "fault": asdict(r), "folder": str(o.folder),
                 "reproduce": r.reproduce(scenarios, args.duration)} for r, o, v in ran if not v.passed]  # fmt: skip
    return {
        "seed": args.seed,
        "busy_loops": args.busy,
        "duration_s": args.duration,
        "runs": len(ran),
        "passed": sum(v.passed for _, _, v in ran),
        "not_run": [f"{r.name}: {v.notes[0]}" for r, o, v in results if o is None],
        "faults_drawn": dict(Counter(r.fault for r, _, _ in ran)),
        "faults_effective": dict(Counter(v.effective_fault for _, _, v in ran)),
        "layouts": dict(Counter(r.layout for r, _, _ in ran)),
        "scenarios": dict(Counter(r.scenario.stem for r, _, _ in ran)),
        "notes": dict(Counter(note for _, _, v in ran for note in v.notes)),
        "failures": failures,
        "wall_time_s": round(wall_s, 1),
        "run_wall_s": {"median": _median(walls), "max": max(walls, default=None)},
        "machine_speed_s": {"before": speed_before, "after": machine_speed_s()},
    }


def _median(values: list[float]) -> float | None:
    values = sorted(values)
    return round(values[len(values) // 2], 2) if values else None


def markdown(report: dict) -> str:
    lines = [f"# Soak: {report['passed']} of {report['runs']} runs passed", "",
             f"Seed {report['seed']}, {report['busy_loops']} busy loops, {report['duration_s']:g} s of sim time a "
             f"run; {report['wall_time_s']:g} s in all (10M-loop {report['machine_speed_s']['before']} s before, "
             f"{report['machine_speed_s']['after']} s after).", ""]  # fmt: skip
    for title, key in (("Faults drawn", "faults_drawn"), ("Faults as they came about", "faults_effective"),
                       ("Layouts", "layouts"), ("Scenarios", "scenarios"), ("Notes", "notes")):  # fmt: skip
        lines += [f"## {title}", "", *(f"- {k}: {n}" for k, n in sorted(report[key].items())), ""]
    lines += ["## Failures", ""] + ([] if report["failures"] else ["None.", ""])
    for f in report["failures"]:
        lines += [f"- **{f['run']}**: {'; '.join(f['problems'])}", f"  - folder: `{f['folder']}`",
                  f"  - again: `{f['reproduce']}`"]  # fmt: skip
    lines += [""] + ([f"Not run: {', '.join(report['not_run'])}", ""] if report["not_run"] else [])
    return "\n".join(lines)

"""``choirbot sweep SWEEP.yaml``: many runs of a scenario on Dask (:mod:`choirbot.sweep`).

Prints a progress line (runs done, failed, remaining, ETA) and the sweep's summary:
the convergence rate, the convergence times, where the table and the plots are. Exit
code 0 when every run has its row and none failed, 1 when some failed, the sweep was
interrupted (``--resume`` finishes it) or its scheduler could not be reached, 2 for bad
input.
"""

from __future__ import annotations

import argparse
import signal
import statistics
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from choirbot.errors import ChoirbotError

if TYPE_CHECKING:
    from choirbot.sweep.engine import Progress, SweepResult


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="choirbot sweep", description="Many runs of a scenario, on Dask "
                                "(docs/sweeps.md): the values of a sweep file, a table of results, plots.")  # fmt: skip
    p.add_argument("sweep", type=Path, help="sweep file (YAML)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="a Dask scheduler started with 'dask scheduler' (default: a local cluster)")  # fmt: skip
    p.add_argument("--workers", type=int, metavar="N", help="the local cluster's workers, a run each (default: cores)")
    p.add_argument("--out", type=Path, help="the sweep's folder (default: the sweep file's out, or results/sweep-NAME)")
    p.add_argument("--resume", action="store_true", help="finish the sweep in its folder: run only what has no row yet")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser().error(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        parser().error("--workers sizes the local cluster; a --scheduler's workers are started with 'dask worker'")
    from choirbot.sweep.engine import run_sweep
    from choirbot.sweep.spec import load_sweep

    # Ctrl-C (SIGINT) interrupts the sweep, as the runner's command line takes it, even
    # where it was started ignoring SIGINT (a shell's background job, which is then only
    # interrupted on purpose: kill -INT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    bar = ProgressLine()
    try:
        sweep = load_sweep(args.sweep)
        result = run_sweep(sweep, out=args.out, scheduler=args.scheduler, workers=args.workers,
                           resume=args.resume, on_progress=bar)  # fmt: skip
    except ChoirbotError as exc:
        bar.end()
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a scheduler that is not there
        bar.end()
        print(f"error: {exc}", file=sys.stderr)
        return 1
    bar.end()
    for line in summary(result):
        print(line)
    return 1 if result.interrupted or result.failed else 0


def summary(result: SweepResult) -> list[str]:
    """The sweep in a few lines: what ran, the convergence rate and times, the files."""
    rows = result.rows
    lines = []
    if result.skipped:
        lines.append(f"{result.skipped} of {result.total} runs were done already (resumed)")
    if result.interrupted:
        lines.append(f"interrupted: {len(rows)} of {result.total} runs have their rows; --resume finishes the rest")
    counts = {o: sum(r["outcome"] == o for r in rows) for o in ("converged", "not converged", "ran", "failed")}
    judged = counts["converged"] + counts["not converged"]
    if judged:
        lines.append(f"converged: {counts['converged']} of {judged} runs ({100 * counts['converged'] / judged:.0f} %)")
    times = sorted(r["convergence_time_s"] for r in rows if r.get("convergence_time_s") is not None)
    if times:
        lines.append(f"convergence time: median {statistics.median(times):.2f} s, {times[0]:.2f}-{times[-1]:.2f} s "
                     "(sim time)")  # fmt: skip
    if counts["failed"]:
        first = next(r for r in rows if r["outcome"] == "failed")
        lines.append(f"failed: {counts['failed']} runs; run {first['run']}: {first['failure_reason']}")
    lines.append(f"table: {result.table[0]} (and {result.table[1].name})")
    if result.plots:
        lines.append(f"plots: {', '.join(p.name for p in result.plots)}")
    lines.append(f"sweep: {result.folder}")
    return lines


class ProgressLine:
    """The sweep's progress: one line redrawn on a terminal, a line per run in a log."""

    def __init__(self) -> None:
        self.live = sys.stdout.isatty()
        self._drawn = False

    def __call__(self, p: Progress) -> None:
        finished = p.skipped + p.done
        eta = "" if p.eta_s is None else f", ETA {_duration(p.eta_s)}"
        text = f"runs: {finished}/{p.total} done, {p.failed} failed, {p.remaining} remaining{eta}"
        if self.live:
            width = 20
            full = int(width * finished / p.total) if p.total else width
            print(f"\r[{'#' * full}{'.' * (width - full)}] {text}  ", end="", flush=True)
            self._drawn = True
        else:
            print(text, flush=True)

    def end(self) -> None:
        if self._drawn:
            print()
            self._drawn = False


def _duration(seconds: float) -> str:
    minutes, s = divmod(round(seconds), 60)
    return f"{minutes} min {s} s" if minutes else f"{s} s"

"""A sweep's runs on Dask: a local cluster, or one started elsewhere with Dask's own commands.

Each run is one task, run by :func:`choirbot.sweep.worker.run_task` in a worker
process (one thread per worker: a run sets its process's DDS environment). A worker
that dies has its task rescheduled on another by Dask's scheduler; a task that raises
is retried once. Every row is kept as it arrives (:mod:`choirbot.sweep.table`), so an
interrupted sweep loses nothing finished and ``resume`` runs only what is missing.
"""

from __future__ import annotations

import logging
import os
import shutil
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from choirbot.sweep.spec import Sweep, SweepError, SweepRun
from choirbot.sweep.table import append_row, failed_row, read_rows, write_table
from choirbot.sweep.version import code_version
from choirbot.sweep.worker import identity, run_task, task_of

SWEEP_FILE = "sweep.yaml"
RUNS = "runs"
#: Retries of a task that raised (a worker's death is Dask's to reschedule:
#: ``distributed.scheduler.allowed-failures``, 3 by default).
RETRIES = 1


@dataclass
class Progress:
    """Where a sweep is: runs done (this time and before), failed, remaining, and the ETA."""

    total: int
    skipped: int
    done: int = 0
    failed: int = 0
    started: float = field(default_factory=time.monotonic)

    @property
    def remaining(self) -> int:
        return self.total - self.skipped - self.done

    @property
    def eta_s(self) -> float | None:
        """Seconds to the end at this session's pace so far (None before the first run ends)."""
        if not self.done:
            return None
        return (time.monotonic() - self.started) / self.done * self.remaining


@dataclass(frozen=True)
class SweepResult:
    """A sweep's ``rows`` (one per run, in the sweep's order; fewer if it was
    interrupted), its ``folder``, and whether it ran to its end."""

    folder: Path
    rows: list[dict[str, Any]]
    total: int
    skipped: int
    interrupted: bool
    table: tuple[Path, Path]
    plots: list[Path]

    @property
    def failed(self) -> int:
        return sum(r["outcome"] == "failed" for r in self.rows)


def sweep_folder(sweep: Sweep, out: Path | None) -> Path:
    """``out``, else the sweep file's ``out``, else ``results/sweep-<name>``."""
    return out or sweep.out or Path("results") / f"sweep-{sweep.name}"


def run_sweep(sweep: Sweep, *, out: Path | None = None, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False,
              on_progress: Callable[[Progress], None] | None = None) -> SweepResult:  # fmt: skip
    """Run every run of ``sweep`` that has no row yet.

    :param scheduler: a Dask scheduler's address (``tcp://HOST:8786``); None: a local
        cluster of ``workers`` workers (default: one per core).
    :param resume: go on with the sweep in the folder, skipping runs with a row for the
        same scenario, options and code version (a failed run is run again); without
        it, a folder that holds a sweep's rows is refused.
    :raises SweepError: for a sweep that cannot run, before any run starts.
    """
    version = code_version(sweep.folder)
    runs = sweep.runs(version)
    sweep.check(runs)
    folder = sweep_folder(sweep, out).resolve()
    kept = read_rows(folder)
    if kept and not resume:
        rows = f"{len(kept)} row{'s' if len(kept) > 1 else ''}"
        raise SweepError(f"{folder} holds a sweep's results already ({rows}): --resume to finish it, "
                         "or --out for a new folder")  # fmt: skip
    (folder / RUNS).mkdir(parents=True, exist_ok=True)
    if sweep.file.resolve() != (folder / SWEEP_FILE).resolve():
        shutil.copyfile(sweep.file, folder / SWEEP_FILE)
    done = {r.key for r in runs if r.key in kept and kept[r.key]["outcome"] != "failed"}
    todo = [r for r in runs if r.key not in done]
    progress = Progress(len(runs), len(done))
    interrupted = False
    if todo:
        interrupted = _run_on_dask(todo, folder, sweep.folder, version, scheduler, workers, progress, on_progress)
    kept = read_rows(folder)
    rows = [kept[r.key] for r in runs if r.key in kept]
    varied = [a.path for a in sweep.axes]
    table = write_table(folder, rows, varied)
    from choirbot.sweep.plots import plot_sweep

    return SweepResult(folder, rows, len(runs), len(done), interrupted, table, plot_sweep(folder, rows, varied))


def _run_on_dask(todo: list[SweepRun], folder: Path, scenario_folder: Path, version: str, scheduler: str | None,
                 workers: int | None, progress: Progress,
                 on_progress: Callable[[Progress], None] | None) -> bool:  # fmt: skip
    """Run ``todo``; True if interrupted (Ctrl-C), the rows so far kept."""
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=min(n, len(todo)), threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR)  # fmt: skip
    client = Client(cluster if cluster is not None else scheduler)
    runs = {}
    session = uuid.uuid4().hex[:8]  # keys unique on a scheduler that other sweeps share
    try:
        for r in todo:
            task = task_of(r, folder / RUNS / r.key, scenario_folder, version)
            future = client.submit(run_task, task, key=f"choirbot-run-{r.index}-{session}", retries=RETRIES, pure=False)
            runs[future] = task
        progress.started = time.monotonic()  # the ETA from the runs' pace, not the cluster's start
        if on_progress:
            on_progress(progress)
        for future in as_completed(list(runs)):
            task = runs.pop(future)
            try:
                row = future.result()
            except Exception as exc:  # noqa: BLE001 (the task raised, or its workers kept dying: the run failed)
                row = {**failed_row(f"{type(exc).__name__}: {exc}"), **identity(task)}
            future.release()  # kept, the result would be run again if its worker died
            append_row(folder, row)
            progress.done += 1
            progress.failed += row["outcome"] == "failed"
            if on_progress:
                on_progress(progress)
        return False
    except KeyboardInterrupt:
        client.cancel(list(runs), force=True)
        return True
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


__all__ = ["Progress", "SweepResult", "run_sweep", "sweep_folder"]

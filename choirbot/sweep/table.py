"""A sweep's results: one row per run, kept as they come and written as one table.

Every finished run's row is appended at once to ``rows.jsonl`` in the sweep's folder,
so an interrupted sweep keeps every row it had and ``--resume`` knows what is done. The
table, ``results.parquet`` and ``results.csv`` beside it, holds the latest row of each
of the sweep's runs, in the sweep's order.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

ROWS_FILE = "rows.jsonl"
PARQUET_FILE = "results.parquet"
CSV_FILE = "results.csv"
#: Every row's columns, after the run's index and before its varied values.
COLUMNS = ("run", "repeat", "key", "outcome", "converged", "convergence_time_s", "metric", "final_metric",
           "min_distance_m", "sim_time_s", "wall_time_s", "real_time_factor", "failure_reason", "folder",
           "host", "worker", "code_version")  # fmt: skip
#: What became of a run: it converged; it ran to its end without (or its law names no
#: convergence metric); or it failed (a process died, start-up timed out, a worker was lost).
OUTCOMES = ("converged", "not converged", "ran", "failed")


def row_of(metrics: Mapping[str, Any], metric: str | None) -> dict[str, Any]:
    """The table's figures of a run from its ``metrics.json``; ``metric``: the key of
    its law's convergence metric (None: the law names none)."""
    complete = bool(metrics.get("complete"))
    converged = bool(metrics.get("converged", False))
    if not complete:
        outcome = "failed"
    elif metric is None:
        outcome = "ran"
    else:
        outcome = "converged" if converged else "not converged"
    reason = "" if outcome in ("converged", "ran") else str(metrics.get("end_reason", ""))
    return {
        "outcome": outcome,
        "converged": converged,
        "convergence_time_s": metrics.get("convergence_time_s"),
        "metric": metric or "",
        "final_metric": metrics.get(f"final_{metric}") if metric else None,
        "min_distance_m": metrics.get("min_pairwise_distance_m"),
        "sim_time_s": metrics.get("sim_time_s"),
        "wall_time_s": metrics.get("wall_time_s"),
        "real_time_factor": metrics.get("performance", {}).get("real_time_factor"),
        "failure_reason": reason,
    }


def failed_row(reason: str) -> dict[str, Any]:
    """The row of a run that gave no metrics at all (its worker lost, an exception)."""
    return {**{c: None for c in COLUMNS}, "outcome": "failed", "converged": False, "failure_reason": reason}


def append_row(folder: Path, row: Mapping[str, Any]) -> None:
    """Keep ``row`` at once: one line, flushed, so nothing finished is lost to a Ctrl-C."""
    with open(folder / ROWS_FILE, "a") as stream:
        stream.write(json.dumps(row, default=str) + "\n")
        stream.flush()


def read_rows(folder: Path) -> dict[str, dict[str, Any]]:
    """Every row kept in ``folder``, the latest of each key (a half-written last line,
    from a sweep killed as it wrote, is left out)."""
    rows: dict[str, dict[str, Any]] = {}
    path = folder / ROWS_FILE
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        rows[row["key"]] = row
    return rows


def write_table(folder: Path, rows: Iterable[Mapping[str, Any]], varied: list[str]) -> tuple[Path, Path]:
    """``results.parquet`` and ``results.csv``: the run's place, its varied values (a
    column each, named by its path), then :data:`COLUMNS`."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    names = ["run", "repeat", *varied, *[c for c in COLUMNS if c not in ("run", "repeat")]]
    rows = list(rows)
    columns = {}
    for name in names:
        values = [row.get(name) if name not in varied else row["values"].get(name) for row in rows]
        if any(isinstance(v, dict) for v in values):  # a set of options (vary: options): as JSON, a text column
            values = [None if v is None else json.dumps(v, sort_keys=True) for v in values]
        try:
            columns[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # values of mixed kinds (a list of 1 and "a"): as text
            columns[name] = pa.array([None if v is None else str(v) for v in values])
    table = pa.table(columns) if rows else pa.table({n: pa.array([], pa.null()) for n in names})
    parquet, csv = folder / PARQUET_FILE, folder / CSV_FILE
    pq.write_table(table, parquet)
    pacsv.write_csv(table, csv)
    return parquet, csv

"""A sweep's summary plots, from its rows: the success rate per value of each varied
field, the distribution of convergence times, and the final metric against each value.

Drawn on :class:`matplotlib.figure.Figure` objects, never through pyplot (as a run's
plots, :mod:`choirbot.viz.plots`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

#: A varied field with more distinct values than this is shown in bins of its range.
CATEGORIES_MAX = 12
BINS = 8
COLOURS = {"converged": "tab:green", "not converged": "tab:orange", "ran": "tab:blue", "failed": "tab:red"}


def plot_sweep(folder: Path, rows: list[Mapping[str, Any]], varied: list[str]) -> list[Path]:
    """Write ``success_rate.png``, ``convergence_times.png`` and ``final_metric.png``
    into ``folder`` (those the rows have data for); return their paths."""
    if not rows:
        return []
    written = []
    axes = varied or ["run"]
    values = {p: [row["values"].get(p) if p in varied else row["run"] for row in rows] for p in axes}
    fig = Figure(figsize=(4.2 * len(axes), 3.4), layout="constrained")
    for ax, path in zip(fig.subplots(1, len(axes), squeeze=False)[0], axes, strict=True):
        labels, groups = _groups(values[path])
        rate = [np.mean([rows[i]["converged"] for i in g]) for g in groups]
        ax.bar(range(len(groups)), rate, color="tab:green")
        for x, (r, g) in enumerate(zip(rate, groups, strict=True)):
            ax.annotate(f"{round(r * len(g))}/{len(g)}", (x, r), ha="center", va="bottom", fontsize=7)
        ax.set_xticks(range(len(groups)), labels, rotation=45 if len(groups) > 6 else 0, fontsize=7)
        ax.set(ylim=(0, 1.1), xlabel=path, ylabel="converged (fraction)", title="success rate")
    written.append(_save(fig, folder / "success_rate.png"))
    times = [(row, row["convergence_time_s"]) for row in rows if row.get("convergence_time_s") is not None]
    if times:
        fig = Figure(figsize=(5, 3.4), layout="constrained")
        ax = fig.subplots()
        first = varied[0] if varied else None
        labels, groups = (["all"], [range(len(times))])
        if first:
            labels, groups = _groups([row["values"].get(first) for row, _ in times])
        bins = np.histogram_bin_edges([t for _, t in times], bins="auto")
        for label, g in zip(labels, groups, strict=True):
            ax.hist([times[i][1] for i in g], bins=bins, histtype="step", lw=1.5,
                    label=f"{first} = {label}" if first else None)  # fmt: skip
        if first and len(groups) > 1:
            ax.legend(fontsize=7)
        ax.set(xlabel="convergence time (s of sim time)", ylabel="runs",
               title=f"convergence times ({len(times)} converged of {len(rows)})")  # fmt: skip
        written.append(_save(fig, folder / "convergence_times.png"))
    final = [row.get("final_metric") is not None for row in rows]
    if any(final):
        metric = next(row["metric"] for row, f in zip(rows, final, strict=True) if f)
        fig = Figure(figsize=(4.2 * len(axes), 3.4), layout="constrained")
        for ax, path in zip(fig.subplots(1, len(axes), squeeze=False)[0], axes, strict=True):
            xs, ticks = _positions(values[path])
            for outcome, colour in COLOURS.items():
                pick = [i for i, row in enumerate(rows) if final[i] and row["outcome"] == outcome]
                if pick:
                    ax.scatter([xs[i] for i in pick], [rows[i]["final_metric"] for i in pick], s=14, c=colour,
                               label=outcome)  # fmt: skip
            if ticks is not None:
                ax.set_xticks(range(len(ticks)), ticks, fontsize=7)
            if all(row["final_metric"] > 0 for row, f in zip(rows, final, strict=True) if f):
                ax.set_yscale("log")
            ax.set(xlabel=path, ylabel=f"final {metric}", title="final metric")
            ax.legend(fontsize=7)
        written.append(_save(fig, folder / "final_metric.png"))
    return written


def _groups(values: list[Any]) -> tuple[list[str], list[list[int]]]:
    """The rows by value (labels, row indices): each distinct value, or for many numbers, bins of their range."""
    distinct = sorted(set(map(_hashable, values)), key=_order)
    if len(distinct) <= CATEGORIES_MAX or not all(_is_number(v) for v in distinct):
        return [str(v) for v in distinct], [[i for i, v in enumerate(values) if _hashable(v) == d] for d in distinct]
    edges = np.linspace(min(values), max(values), BINS + 1)
    which = np.clip(np.digitize(values, edges[1:-1]), 0, BINS - 1)
    labels, groups = [], []
    for b in range(BINS):
        members = [i for i in range(len(values)) if which[i] == b]
        if members:
            labels.append(f"{edges[b]:.3g}-{edges[b + 1]:.3g}")
            groups.append(members)
    return labels, groups


def _positions(values: list[Any]) -> tuple[list[float], list[str] | None]:
    """Where each row goes on the x axis: its number, or the place of its category (with the ticks' labels)."""
    if all(_is_number(v) for v in values):
        return [float(v) for v in values], None
    distinct = sorted(set(map(_hashable, values)), key=_order)
    return [float(distinct.index(_hashable(v))) for v in values], [str(d) for d in distinct]


def _hashable(value: Any) -> Any:
    return value if isinstance(value, (int, float, str, bool, type(None))) else str(value)


def _order(value: Any) -> tuple:
    return (0, value, "") if _is_number(value) else (1, 0, str(value))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    return path

"""A run's plots: the summary ``plot.png`` and one PNG per view, and runs side by side.

Drawn on :class:`matplotlib.figure.Figure` objects, never through pyplot: a process
that plots a run (a notebook, a test, a sweep's worker) keeps its own backend and
figure registry as it was.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from functools import partial
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from choirbot.core.graphs import edges
from choirbot.core.metrics import Series, align_target
from choirbot.core.proximity import min_pairwise_distance
from choirbot.core.run_data import RunData

LEGEND_MAX = 12  # robots or edges named in a legend
#: More series than this (a large team's robots or edges) are drawn as their spread:
#: the range, the median and the largest, not a line each nobody can tell apart.
SPREAD_OVER = 50


def draw_lines(ax, t: np.ndarray, values: np.ndarray, labels: list[str], lw: float = 0.9) -> None:
    """One line per column of ``values`` (T, K), each labelled while a legend of them
    stays readable; more than :data:`SPREAD_OVER`, their spread at each time instead."""
    if values.shape[1] <= SPREAD_OVER:
        for k, label in enumerate(labels):
            ax.plot(t, values[:, k], lw=lw, label=_label(label, len(labels)))
        return
    low, mid, high = np.min(values, axis=1), np.median(values, axis=1), np.max(values, axis=1)
    ax.fill_between(t, low, high, color="C0", alpha=0.25, lw=0, label=f"range of the {values.shape[1]}")
    ax.plot(t, mid, color="C0", lw=1.0, label="median")
    ax.plot(t, high, color="C3", lw=1.0, label="largest")


def draw_trajectories(ax, run: RunData) -> None:
    """Every robot's path (leaders' ends as squares), and where the law takes the team:
    its ``goal``, or the target moved onto the team with the graph's edges."""
    positions, scenario = run.states[:, :, :2], run.scenario
    colours = []
    for i in range(positions.shape[1]):
        leader = i in scenario.leaders
        label = _label(f"agent {i}" + (" (leader)" if leader else ""), positions.shape[1])
        (line,) = ax.plot(positions[:, i, 0], positions[:, i, 1], lw=1.2, label=label)
        colours.append(line.get_color())
        ax.plot(*positions[0, i], "o", color=line.get_color(), mfc="none")
        ax.plot(*positions[-1, i], "s" if leader else "o", color=line.get_color())
    if run.tasks:
        draw_tasks(ax, run, colours)
    c = run.convergence
    if c is not None and c.goal is not None:
        ax.plot(*c.goal_at(run.positions[-1], scenario, run.times[-1])[:, :2].T, "k--x", lw=0.8, label=c.goal_label)
    elif scenario.target is not None:
        aligned = align_target(run.positions[-1], scenario.target[:, : run.positions.shape[2]])[:, :2]
        for i, j in edges(scenario.adjacency):
            ax.plot(*aligned[[i, j]].T, "k--", lw=0.6)
        ax.plot(*aligned.T, "kx", label="target (aligned)")
    ends = "o start, ● end" + (", ■ leader" if scenario.leaders else "")
    ax.set(aspect="equal", title=f"trajectories ({ends})", xlabel="x (m)", ylabel="y (m)")
    # matplotlib's "best" place looks at every point of every line: 4 s for a thousand robots' paths
    ax.legend(fontsize=7, loc="best" if positions.shape[1] <= SPREAD_OVER else "upper right")


def draw_tasks(ax, run: RunData, colours: list[str]) -> None:
    """A task assignment's tasks: each served one filled in the colour of the robot that
    served it, those still open at the end hollow."""
    served = [m for m in run.tasks if m.robot is not None]
    still = [m for m in run.tasks if m.robot is None]
    if served:
        xy = np.array([m.position for m in served])
        label = f"task served ({len(served)}), by the robot of its colour"
        ax.scatter(xy[:, 0], xy[:, 1], marker="D", s=28, c=[colours[m.robot] for m in served], edgecolors="k",
                   linewidths=0.5, zorder=3, label=label)  # fmt: skip
    if still:
        xy = np.array([m.position for m in still])
        ax.scatter(xy[:, 0], xy[:, 1], marker="D", s=28, facecolors="none", edgecolors="k", linewidths=0.8,
                   zorder=3, label="task open at the end")  # fmt: skip


def _label(text: str, lines: int) -> str | None:
    """A legend entry per robot or edge only while a legend of them stays readable."""
    return text if lines <= LEGEND_MAX else None


def draw_convergence(ax, run: RunData) -> None:
    """The law's metric over time (each of its components, if it has them), against the tolerance."""
    c = run.convergence
    positions = run.positions
    if c.components is not None:
        series = [c.parts(p, run.scenario, t) for p, t in zip(positions, run.times, strict=True)]
        ax.set_yscale("log")
        draw_lines(ax, run.t, np.array([v for v, _ in series]), series[0][1])
    else:
        metric = [c.value(p, run.scenario, t) for p, t in zip(positions, run.times, strict=True)]
        ax.semilogy(run.t, metric, lw=1.2, label=c.name)
    ax.axhline(run.tol, color="k", ls=":", label=f"tol {run.tol:g} m")
    ax.set(title=c.name, xlabel="sim time (s)", ylabel="m")
    ax.legend(fontsize=7, ncol=2)


def draw_series(ax, run: RunData, panel: Series) -> None:
    """One panel of the law's own time series (:attr:`Convergence.series`)."""
    title, unit, values, labels = panel
    draw_lines(ax, run.t, values, labels)
    ax.axhline(0.0, color="k", ls=":", lw=0.6)
    ax.set(title=title, xlabel="sim time (s)", ylabel=unit)
    ax.legend(fontsize=7, ncol=2)


def draw_min_distance(ax, run: RunData) -> None:
    ax.plot(run.t, [min_pairwise_distance(p) for p in run.positions])
    ax.axhline(run.collision_m, color="r", ls=":", label=f"touching {run.collision_m:g} m")
    if run.scenario.safety is not None:
        kept = run.scenario.safety.distance_m
        ax.axhline(kept, color="g", ls="--", lw=0.8, label=f"safety distance {kept:g} m")
    ax.set(title="minimum distance between robots", xlabel="sim time (s)", ylabel="m", ylim=(0, None))
    ax.legend(fontsize=7)


def draw_altitude(ax, run: RunData) -> None:
    """A flying team's height over time, each flyer's takeoff height dotted."""
    for i in range(run.states.shape[1]):
        (line,) = ax.plot(run.t, run.states[:, i, 5], lw=0.9, label=_label(f"agent {i}", run.states.shape[1]))
        ax.axhline(run.scenario.takeoff_heights[i], color=line.get_color(), ls=":", lw=0.6)
    ax.set(title="height of each flyer (dotted: its takeoff height)", xlabel="sim time (s)", ylabel="m", ylim=(0, None))
    ax.legend(fontsize=7, ncol=2)


def draw_commands(axes, run: RunData) -> None:
    """Each robot's measured speed (and turn rate, for one that moves along its heading:
    a unicycle's forward speed and turn rate, either way), against its limits."""
    model = run.scenario.model
    heading = not model.holonomic
    rows = [("v", "m/s", model.max_speed)] + ([("w", "rad/s", model.max_angular)] if heading else [])
    for k, (name, unit, limit) in enumerate(rows):
        ax = axes[k]
        draw_lines(ax, run.t, run.states[:, :, 3 + k], [f"agent {i}" for i in range(run.states.shape[1])], lw=0.8)
        for sign in (1, -1) if heading else (1,):
            ax.axhline(sign * limit, color="r", ls=":", label=f"limit {limit:g} {unit}" if sign > 0 else None)
        title = f"{name} of each robot" if heading else "speed of each robot"
        ax.set(title=title, xlabel="sim time (s)", ylabel=unit)
        ax.legend(fontsize=7, ncol=2)


def plot_run(folder: Path, run: RunData) -> list[Path]:
    """Write the summary ``plot.png``, one PNG per view (trajectories, the law's metric
    as its ``plot_file``, minimum distance, commands) and the run's video
    (:func:`choirbot.viz.video.write_video`); return their paths."""
    from choirbot.viz.video import write_video

    return [*plot_pngs(folder, run), write_video(folder, run)]


#: The summary of a run's views, side by side (:func:`summary_views`), and the PNGs it leaves out.
SUMMARY, COMMANDS, ALTITUDE = "plot.png", "commands.png", "altitude.png"
#: Every PNG's resolution; the summary's panels are this many inches high.
DPI, SUMMARY_IN = 110, 5.0


def plot_pngs(folder: Path, run: RunData, names: Collection[str] | None = None) -> list[Path]:
    """The PNGs of :func:`plot_run`, without the video (of those, only ``names``, if
    given); the summary is put together from its views' pictures, not drawn again."""
    names = [*png_figures(run), SUMMARY] if names is None else names
    views = summary_views(run) if SUMMARY in names else []
    pictures = {}
    for name, draw in png_figures(run).items():
        if name in names or name in views:
            pictures[name] = _picture(draw())
            pictures[name].save(folder / name)
    paths = [folder / name for name in pictures]
    if views:
        _side_by_side([pictures[name] for name in views]).save(folder / SUMMARY)
        paths.insert(0, folder / SUMMARY)
    return paths


def summary_views(run: RunData) -> list[str]:
    """The views the summary shows: the trajectories, the law's metric, the minimum distance."""
    return [name for name in png_figures(run) if name not in (COMMANDS, ALTITUDE)]


def _picture(fig: Figure) -> Image.Image:
    """A figure drawn, laid out to fit its labels."""
    fig.set_dpi(DPI)
    fig.tight_layout()
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return Image.fromarray(np.asarray(canvas.buffer_rgba())).convert("RGB")


def _side_by_side(pictures: list[Image.Image]) -> Image.Image:
    """Pictures in a row, each scaled to the summary's height."""
    height = round(SUMMARY_IN * DPI)
    scaled = [p.resize((round(p.width * height / p.height), height), Image.Resampling.LANCZOS) for p in pictures]
    row = Image.new("RGB", (sum(p.width for p in scaled), height), "white")
    x = 0
    for p in scaled:
        row.paste(p, (x, 0))
        x += p.width
    return row


def png_figures(run: RunData) -> dict[str, Callable[[], Figure]]:
    """Each PNG but the summary, by file name, and what draws its figure: the
    trajectories, the law's metric (its ``plot_file``, the law's own series under it),
    the minimum distance, the commands, a flying team's altitude."""
    views = [("trajectories.png", draw_trajectories, (7, 7))]
    if run.convergence is not None:
        views.append((run.convergence.plot_file, draw_convergence, (8, 5)))
    views.append(("min_distance.png", draw_min_distance, (8, 5)))

    def view(draw: Callable, width: float, height: float) -> Figure:
        c = run.convergence
        panels = c.series(run.times, run.positions, run.scenario) if draw is draw_convergence and c.series else []
        fig = Figure(figsize=(width, height * (1 + 0.7 * len(panels))))
        axes = fig.subplots(1 + len(panels), 1, squeeze=False, sharex=bool(panels))[:, 0]
        draw(axes[0], run)
        for ax, panel in zip(axes[1:], panels, strict=True):
            draw_series(ax, run, panel)
        return fig

    def commands() -> Figure:
        rows = 1 if run.scenario.model.holonomic else 2
        fig = Figure(figsize=(8, 3.5 * rows))
        draw_commands(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0], run)
        return fig

    def altitude() -> Figure:
        fig = Figure(figsize=(8, 4))
        draw_altitude(fig.subplots(), run)
        return fig

    figures: dict[str, Callable[[], Figure]] = {name: partial(view, draw, *size) for name, draw, size in views}
    figures[COMMANDS] = commands
    if run.scenario.model.lands:  # against its takeoff heights
        figures[ALTITUDE] = altitude
    return figures


def plot_comparison(runs: dict[str, RunData], path: Path) -> Path:
    """Runs side by side, one column each (titled by its key): trajectories above,
    minimum distance below (``choirbot plot RUN RUN ...``)."""
    fig = Figure(figsize=(6 * len(runs), 9))
    axes = fig.subplots(2, len(runs), squeeze=False, gridspec_kw={"height_ratios": [2, 1]})
    for k, (title, run) in enumerate(runs.items()):
        draw_trajectories(axes[0, k], run)
        axes[0, k].set_title(title)
        draw_min_distance(axes[1, k], run)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path

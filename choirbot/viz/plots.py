"""A run's plots: the summary ``plot.png`` and one PNG per view, and runs side by side.

Drawn on :class:`matplotlib.figure.Figure` objects, never through pyplot: a process
that plots a run (a notebook, a test, a sweep's worker) keeps its own backend and
figure registry as it was.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from choirbot.core.graphs import edges
from choirbot.core.metrics import Series, align_target, min_pairwise_distance
from choirbot.core.run_data import RunData

LEGEND_MAX = 12  # robots or edges named in a legend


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
    ax.legend(fontsize=7)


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
        values, labels = np.array([v for v, _ in series]), series[0][1]
        for k, label in enumerate(labels):
            ax.semilogy(run.t, values[:, k], lw=0.9, label=_label(label, len(labels)))
    else:
        metric = [c.value(p, run.scenario, t) for p, t in zip(positions, run.times, strict=True)]
        ax.semilogy(run.t, metric, lw=1.2, label=c.name)
    ax.axhline(run.tol, color="k", ls=":", label=f"tol {run.tol:g} m")
    ax.set(title=c.name, xlabel="sim time (s)", ylabel="m")
    ax.legend(fontsize=7, ncol=2)


def draw_series(ax, run: RunData, panel: Series) -> None:
    """One panel of the law's own time series (:attr:`Convergence.series`)."""
    title, unit, values, labels = panel
    for k, label in enumerate(labels):
        ax.plot(run.t, values[:, k], lw=0.9, label=_label(label, len(labels)))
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
    """Each robot's measured speed (and turn rate, for unicycles), against its limits."""
    model = run.scenario.model
    rows = [("v", "m/s", model.max_speed)] + ([("w", "rad/s", model.max_angular)] if model.unicycle else [])
    for k, (name, unit, limit) in enumerate(rows):
        ax = axes[k]
        for i in range(run.states.shape[1]):
            ax.plot(run.t, run.states[:, i, 3 + k], lw=0.8, label=_label(f"agent {i}", run.states.shape[1]))
        for sign in (1, -1) if model.unicycle else (1,):
            ax.axhline(sign * limit, color="r", ls=":", label=f"limit {limit:g} {unit}" if sign > 0 else None)
        title = f"{name} of each robot" if model.unicycle else "speed of each robot"
        ax.set(title=title, xlabel="sim time (s)", ylabel=unit)
        ax.legend(fontsize=7, ncol=2)


def plot_run(folder: Path, run: RunData) -> list[Path]:
    """Write the summary ``plot.png``, one PNG per view (trajectories, the law's metric
    as its ``plot_file``, minimum distance, commands) and the run's video
    (:func:`choirbot.viz.video.write_video`); return their paths."""
    from choirbot.viz.video import write_video

    return [*plot_pngs(folder, run), write_video(folder, run)]


def plot_pngs(folder: Path, run: RunData) -> list[Path]:
    """The PNGs of :func:`plot_run`, without the video."""
    views = [("trajectories.png", draw_trajectories, (7, 7))]
    if run.convergence is not None:
        views.append((run.convergence.plot_file, draw_convergence, (8, 5)))
    views.append(("min_distance.png", draw_min_distance, (8, 4)))
    c = run.convergence
    series = c.series(run.times, run.positions, run.scenario) if c is not None and c.series else []
    summary = Figure(figsize=(16 if len(views) == 3 else 11, 5))
    axes = summary.subplots(1, len(views))
    for ax, (_, draw, _) in zip(axes, views, strict=True):
        draw(ax, run)
    figures = {"plot.png": summary}
    for name, draw, (width, height) in views:
        panels = series if series and draw is draw_convergence else []
        fig = Figure(figsize=(width, height * (1 + 0.7 * len(panels))))
        axes = fig.subplots(1 + len(panels), 1, squeeze=False, sharex=bool(panels))[:, 0]
        draw(axes[0], run)
        for ax, panel in zip(axes[1:], panels, strict=True):
            draw_series(ax, run, panel)
        figures[name] = fig
    rows = 2 if run.scenario.model.unicycle else 1
    fig = Figure(figsize=(8, 3.5 * rows))
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)
    draw_commands(axes[:, 0], run)
    figures["commands.png"] = fig
    if run.scenario.model.flies:
        fig = Figure(figsize=(8, 4))
        draw_altitude(fig.subplots(), run)
        figures["altitude.png"] = fig
    paths = []
    for name, fig in figures.items():
        fig.tight_layout()
        fig.savefig(folder / name, dpi=110)
        paths.append(folder / name)
    return paths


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

"""A run's results folder: metrics JSON, trajectories CSV, PNG plots and the video."""

from __future__ import annotations

import json
import signal
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from choirbot.core.graphs import edges
from choirbot.core.metrics import Convergence, align_target, min_pairwise_distance
from choirbot.core.scenario import Scenario
from choirbot.errors import ChoirbotError

if TYPE_CHECKING:
    from choirbot.runner.laws import Law


def write_metrics(folder: Path, metrics: dict) -> Path:
    path = folder / "metrics.json"
    path.write_text(json.dumps(metrics, indent=2) + "\n")
    return path


def write_trajectories(folder: Path, times: np.ndarray, states: np.ndarray, namespaces: list[str]) -> Path:
    """One row per sample: t, then x, y, yaw, v, w of each robot."""
    path = folder / "trajectories.csv"
    header = ["t"] + [f"{ns}_{q}" for ns in namespaces for q in ("x", "y", "yaw", "v", "w")]
    rows = np.column_stack([times, states.reshape(len(times), -1)])
    # every digit: the file holds the samples exactly (lockstep runs repeat to the bit)
    np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return path


LEGEND_MAX = 12  # robots or edges named in a legend


@dataclass
class RunData:
    """What the plots need: samples ``times`` (T,) and ``states`` (T, N, 5: x, y, yaw, v, w),
    the scenario (graph, target, robot model), the law's convergence metric (None if it
    names none) and the run's tolerance."""

    times: np.ndarray
    states: np.ndarray
    scenario: Scenario
    convergence: Convergence | None
    tol: float | None

    @property
    def t(self) -> np.ndarray:
        return self.times - self.times[0]

    @property
    def collision_m(self) -> float:
        """Two robots closer than this (m) touch: twice the footprint's radius."""
        return 2 * self.scenario.model.footprint_radius


def read_bag(path: Path, scenario_file: Path | None = None) -> RunData:
    """A recording's odometry, with the scenario (default: ``scenario.yaml`` beside the bag)."""
    from choirbot.cli.bag import odometry_samples

    scenario_file = scenario_file or path.parent / "scenario.yaml"
    if not scenario_file.exists():
        raise ChoirbotError(f"{scenario_file} not found: give the run's scenario with --scenario")
    scenario, law = _scenario(scenario_file)
    times, states = odometry_samples(path, scenario.namespaces, holonomic=not scenario.model.unicycle)
    return RunData(times, states, scenario, law.convergence, scenario.tolerance_m)


def read_run(folder: Path) -> RunData:
    """A results folder's samples and scenario, for plotting it again."""
    for name in ("trajectories.csv", "scenario.yaml"):
        if not (folder / name).exists():
            raise ChoirbotError(f"{folder / name} not found: is {folder} the results folder of a run?")
    rows = np.atleast_2d(np.loadtxt(folder / "trajectories.csv", delimiter=",", skiprows=1))
    scenario, law = _scenario(folder / "scenario.yaml")
    states = rows[:, 1:].reshape(len(rows), -1, 5)
    return RunData(rows[:, 0], states, scenario, law.convergence, scenario.tolerance_m)


def _scenario(path: Path) -> tuple[Scenario, Law]:
    from choirbot.core.scenario import load_scenario
    from choirbot.runner.laws import resolve_law

    scenario = load_scenario(path)
    try:
        return scenario, resolve_law(scenario)
    except ChoirbotError as exc:
        raise ChoirbotError(f"{path}: {exc}") from None


def draw_trajectories(ax, run: RunData) -> None:
    """Every robot's path (leaders' ends as squares), and where the law takes the team:
    its ``goal``, or the target moved onto the team with the graph's edges."""
    positions, scenario = run.states[:, :, :2], run.scenario
    for i in range(positions.shape[1]):
        leader = i in scenario.leaders
        label = _label(f"agent {i}" + (" (leader)" if leader else ""), positions.shape[1])
        (line,) = ax.plot(positions[:, i, 0], positions[:, i, 1], lw=1.2, label=label)
        ax.plot(*positions[0, i], "o", color=line.get_color(), mfc="none")
        ax.plot(*positions[-1, i], "s" if leader else "o", color=line.get_color())
    c = run.convergence
    if c is not None and c.goal is not None:
        ax.plot(*np.asarray(c.goal(positions[-1], scenario)).T, "k--x", lw=0.8, label=c.goal_label)
    elif scenario.target is not None:
        aligned = align_target(positions[-1], scenario.target[:, :2])
        for i, j in edges(scenario.adjacency):
            ax.plot(*aligned[[i, j]].T, "k--", lw=0.6)
        ax.plot(*aligned.T, "kx", label="target (aligned)")
    ends = "o start, ● end" + (", ■ leader" if scenario.leaders else "")
    ax.set(aspect="equal", title=f"trajectories ({ends})", xlabel="x (m)", ylabel="y (m)")
    ax.legend(fontsize=7)


def _label(text: str, lines: int) -> str | None:
    """A legend entry per robot or edge only while a legend of them stays readable."""
    return text if lines <= LEGEND_MAX else None


def draw_convergence(ax, run: RunData) -> None:
    """The law's metric over time (each of its components, if it has them), against the tolerance."""
    c = run.convergence
    positions = run.states[:, :, :2]
    if c.components is not None:
        series = [c.components(p, run.scenario) for p in positions]
        values, labels = np.array([v for v, _ in series]), series[0][1]
        for k, label in enumerate(labels):
            ax.semilogy(run.t, values[:, k], lw=0.9, label=_label(label, len(labels)))
    else:
        ax.semilogy(run.t, [c.metric(p, run.scenario) for p in positions], lw=1.2, label=c.name)
    ax.axhline(run.tol, color="k", ls=":", label=f"tol {run.tol:g} m")
    ax.set(title=c.name, xlabel="sim time (s)", ylabel="m")
    ax.legend(fontsize=7, ncol=2)


def draw_min_distance(ax, run: RunData) -> None:
    ax.plot(run.t, [min_pairwise_distance(p) for p in run.states[:, :, :2]])
    ax.axhline(run.collision_m, color="r", ls=":", label=f"touching {run.collision_m:g} m")
    if run.scenario.safety is not None:
        kept = run.scenario.safety.distance_m
        ax.axhline(kept, color="g", ls="--", lw=0.8, label=f"safety distance {kept:g} m")
    ax.set(title="minimum distance between robots", xlabel="sim time (s)", ylabel="m", ylim=(0, None))
    ax.legend(fontsize=7)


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


def plot_run(folder: Path, run: RunData, *, video_alongside: bool = False) -> list[Path]:
    """Write the summary ``plot.png``, one PNG per view (trajectories, the law's metric
    as its ``plot_file``, minimum distance, commands) and the run's video
    (:func:`choirbot.viz.video.write_video`); return their paths.

    With ``video_alongside`` (``folder`` holds the run's ``trajectories.csv`` and
    ``scenario.yaml``, as the runner writes them) a second process draws the video from
    those files meanwhile: the PNGs and the video each take a core, and the run's
    results are out about two seconds sooner (the flagship's PNGs take 5 s here, its
    video 1.7 s, and the second process 1.5 s to start).
    """
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from choirbot.viz.video import write_video

    pool = None
    if video_alongside:  # Ctrl-C is the runner's to handle, not the drawing process's
        pool = ProcessPoolExecutor(1, mp_context=get_context("spawn"), initializer=signal.signal,
                                   initargs=(signal.SIGINT, signal.SIG_IGN))  # fmt: skip
    video = pool.submit(video_of, folder, run.tol) if pool is not None else None
    try:
        paths = _plot_pngs(folder, run)
        if video is None:
            paths.append(write_video(folder, run))
            return paths
        try:
            paths.append(video.result())
        except ChoirbotError:
            raise
        except Exception as exc:  # the process died, say: the run keeps its metrics
            raise ChoirbotError(f"the video's process failed: {type(exc).__name__}: {exc}") from exc
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return paths


def video_of(folder: Path, tol: float | None) -> Path:
    """The video of a results folder (:func:`read_run`), at the run's tolerance ``tol``."""
    from choirbot.viz.video import write_video

    return write_video(folder, replace(read_run(folder), tol=tol))


def _plot_pngs(folder: Path, run: RunData) -> list[Path]:

    views = [("trajectories.png", draw_trajectories, (7, 7))]
    if run.convergence is not None:
        views.append((run.convergence.plot_file, draw_convergence, (8, 5)))
    views.append(("min_distance.png", draw_min_distance, (8, 4)))
    summary, axes = plt.subplots(1, len(views), figsize=(16 if len(views) == 3 else 11, 5))
    for ax, (_, draw, _) in zip(axes, views, strict=True):
        draw(ax, run)
    figures = {"plot.png": summary}
    for name, draw, size in views:
        fig, ax = plt.subplots(figsize=size)
        draw(ax, run)
        figures[name] = fig
    rows = 2 if run.scenario.model.unicycle else 1
    fig, axes = plt.subplots(rows, 1, figsize=(8, 3.5 * rows), sharex=True, squeeze=False)
    draw_commands(axes[:, 0], run)
    figures["commands.png"] = fig
    paths = []
    for name, fig in figures.items():
        fig.tight_layout()
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        paths.append(folder / name)
    return paths


def plot_comparison(runs: dict[str, RunData], path: Path) -> Path:
    """Runs side by side, one column each (titled by its key): trajectories above,
    minimum distance below (``choirbot plot RUN RUN ...``)."""
    fig, axes = plt.subplots(2, len(runs), figsize=(6 * len(runs), 9), squeeze=False,
                             gridspec_kw={"height_ratios": [2, 1]})  # fmt: skip
    for k, (title, run) in enumerate(runs.items()):
        draw_trajectories(axes[0, k], run)
        axes[0, k].set_title(title)
        draw_min_distance(axes[1, k], run)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path

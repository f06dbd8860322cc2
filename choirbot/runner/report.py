"""A run's results folder: metrics JSON, trajectories CSV, and PNG plots."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from choirbot.core.formation import align_target, edges, min_pairwise_distance
from choirbot.core.metrics import max_edge_error_series
from choirbot.core.unicycle import BURGER, UnicycleLimits
from choirbot.errors import ChoirbotError


def write_metrics(folder: Path, metrics: dict) -> Path:
    path = folder / "metrics.json"
    path.write_text(json.dumps(metrics, indent=2) + "\n")
    return path


def write_trajectories(folder: Path, times: np.ndarray, states: np.ndarray, namespaces: list[str]) -> Path:
    """One row per sample: t, then x, y, yaw, v, w of each robot."""
    path = folder / "trajectories.csv"
    header = ["t"] + [f"{ns}_{q}" for ns in namespaces for q in ("x", "y", "yaw", "v", "w")]
    rows = np.column_stack([times, states.reshape(len(times), -1)])
    np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="", fmt="%.6f")
    return path


#: Two robots closer than this (m) count as a collision in the plots (Burger: 2 x 0.105 m, plus margin).
COLLISION_M = 0.25
LEGEND_MAX = 12  # robots or edges named in a legend


@dataclass
class RunData:
    """What the plots need: samples ``times`` (T,) and ``states`` (T, N, 5: x, y, yaw, v, w)
    plus the scenario's desired distances and target, and the run's tolerances."""

    times: np.ndarray
    states: np.ndarray
    distances: np.ndarray
    target: np.ndarray
    tol: float
    collision_m: float = COLLISION_M

    @property
    def t(self) -> np.ndarray:
        return self.times - self.times[0]


def read_bag(path: Path, scenario_file: Path | None = None) -> RunData:
    """A recording's odometry, with the scenario (default: ``scenario.yaml`` beside the bag)."""
    from choirbot.cli.bag import odometry_samples
    from choirbot.core.scenario import load_scenario

    scenario_file = scenario_file or path.parent / "scenario.yaml"
    if not scenario_file.exists():
        raise ChoirbotError(f"{scenario_file} not found: give the run's scenario with --scenario")
    scenario = load_scenario(scenario_file)
    times, states = odometry_samples(path, scenario.namespaces)
    return RunData(times, states, scenario.weights, scenario.target, scenario.tolerance_m)


def read_run(folder: Path) -> RunData:
    """A results folder's samples and scenario, for plotting it again."""
    from choirbot.core.scenario import load_scenario

    for name in ("trajectories.csv", "scenario.yaml"):
        if not (folder / name).exists():
            raise ChoirbotError(f"{folder / name} not found: is {folder} the results folder of a run?")
    rows = np.atleast_2d(np.loadtxt(folder / "trajectories.csv", delimiter=",", skiprows=1))
    scenario = load_scenario(folder / "scenario.yaml")
    states = rows[:, 1:].reshape(len(rows), -1, 5)
    return RunData(rows[:, 0], states, scenario.weights, scenario.target, scenario.tolerance_m)


def draw_trajectories(ax, run: RunData) -> None:
    positions = run.states[:, :, :2]
    for i in range(positions.shape[1]):
        (line,) = ax.plot(
            positions[:, i, 0], positions[:, i, 1], lw=1.2, label=_label(f"agent {i}", positions.shape[1])
        )
        ax.plot(*positions[0, i], "o", color=line.get_color(), mfc="none")
        ax.plot(*positions[-1, i], "o", color=line.get_color())
    aligned = align_target(positions[-1], run.target[:, :2])
    for i, j in edges(run.distances):
        ax.plot(*aligned[[i, j]].T, "k--", lw=0.6)
    ax.plot(*aligned.T, "kx", label="target (aligned)")
    ax.set(aspect="equal", title="trajectories (o start, ● end)", xlabel="x (m)", ylabel="y (m)")
    ax.legend(fontsize=7)


def _label(text: str, lines: int) -> str | None:
    """A legend entry per robot or edge only while a legend of them stays readable."""
    return text if lines <= LEGEND_MAX else None


def draw_edge_errors(ax, run: RunData) -> None:
    errors = max_edge_error_series(run.states[:, :, :2], run.distances)
    pairs = edges(run.distances)
    for k, (i, j) in enumerate(pairs):
        ax.semilogy(run.t, errors[:, k], lw=0.9, label=_label(f"{i}-{j}", len(pairs)))
    ax.axhline(run.tol, color="k", ls=":", label=f"tol {run.tol:g} m")
    ax.set(title="| |x_i - x_j| - d_ij | per edge", xlabel="sim time (s)", ylabel="m")
    ax.legend(fontsize=7, ncol=2)


def draw_min_distance(ax, run: RunData) -> None:
    ax.plot(run.t, [min_pairwise_distance(p) for p in run.states[:, :, :2]])
    ax.axhline(run.collision_m, color="r", ls=":", label=f"collision {run.collision_m:g} m")
    ax.set(title="minimum distance between robots", xlabel="sim time (s)", ylabel="m", ylim=(0, None))
    ax.legend(fontsize=7)


def draw_commands(axes, run: RunData, limits: UnicycleLimits = BURGER) -> None:
    """Each robot's measured v and w, against the robot's limits."""
    for k, (name, unit, limit) in enumerate((("v", "m/s", limits.max_linear), ("w", "rad/s", limits.max_angular))):
        ax = axes[k]
        for i in range(run.states.shape[1]):
            ax.plot(run.t, run.states[:, i, 3 + k], lw=0.8, label=_label(f"agent {i}", run.states.shape[1]))
        for sign in (1, -1):
            ax.axhline(sign * limit, color="r", ls=":", label=f"limit {limit:g} {unit}" if sign > 0 else None)
        ax.set(title=f"{name} of each robot", xlabel="sim time (s)", ylabel=unit)
        ax.legend(fontsize=7, ncol=2)


def plot_run(folder: Path, run: RunData) -> list[Path]:
    """Write the summary ``plot.png`` and one PNG per view; return their paths."""
    paths = []
    summary, axes = plt.subplots(1, 3, figsize=(16, 5))
    for ax, draw in zip(axes, (draw_trajectories, draw_edge_errors, draw_min_distance), strict=True):
        draw(ax, run)
    figures = {"plot.png": summary}
    for name, draw, size in (
        ("trajectories.png", draw_trajectories, (7, 7)),
        ("edge_errors.png", draw_edge_errors, (8, 5)),
        ("min_distance.png", draw_min_distance, (8, 4)),
    ):
        fig, ax = plt.subplots(figsize=size)
        draw(ax, run)
        figures[name] = fig
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    draw_commands(axes, run)
    figures["commands.png"] = fig
    for name, fig in figures.items():
        fig.tight_layout()
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        paths.append(folder / name)
    return paths

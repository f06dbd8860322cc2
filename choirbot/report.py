"""A run's results folder: metrics JSON, trajectories CSV, and a PNG plot."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .formation import align_target, edges, min_pairwise_distance
from .metrics import max_edge_error_series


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


def plot_run(
    folder: Path,
    times: np.ndarray,
    states: np.ndarray,
    distances: np.ndarray,
    target: np.ndarray,
    tol: float,
    collision_m: float,
) -> Path:
    """Trajectories with the aligned target, edge errors and minimum distance over time."""
    positions = states[:, :, :2]
    fig, (ax_xy, ax_err, ax_min) = plt.subplots(1, 3, figsize=(16, 5))
    for i in range(positions.shape[1]):
        (line,) = ax_xy.plot(positions[:, i, 0], positions[:, i, 1], lw=1.2, label=f"agent {i}")
        ax_xy.plot(*positions[0, i], "o", color=line.get_color(), mfc="none")
        ax_xy.plot(*positions[-1, i], "o", color=line.get_color())
    aligned = align_target(positions[-1], target[:, :2])
    for i, j in edges(distances):
        ax_xy.plot(*aligned[[i, j]].T, "k--", lw=0.6)
    ax_xy.plot(*aligned.T, "kx", label="target (aligned)")
    ax_xy.set(aspect="equal", title="trajectories (o start, ● end)", xlabel="x (m)", ylabel="y (m)")
    ax_xy.legend(fontsize=7)
    t = times - times[0]
    errors = max_edge_error_series(positions, distances)
    for k, (i, j) in enumerate(edges(distances)):
        ax_err.semilogy(t, errors[:, k], lw=0.9, label=f"{i}-{j}")
    ax_err.axhline(tol, color="k", ls=":", label=f"tol {tol:g} m")
    ax_err.set(title="| |x_i - x_j| - d_ij | per edge", xlabel="sim time (s)", ylabel="m")
    ax_err.legend(fontsize=7, ncol=2)
    ax_min.plot(t, [min_pairwise_distance(p) for p in positions])
    ax_min.axhline(collision_m, color="r", ls=":", label=f"{collision_m:g} m")
    ax_min.set(title="minimum distance between robots", xlabel="sim time (s)", ylabel="m")
    ax_min.legend(fontsize=7)
    fig.tight_layout()
    path = folder / "plot.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

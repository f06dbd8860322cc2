"""What a formation run achieved, computed from its recorded samples (plain numpy)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from choirbot.core.formation import edge_errors, max_edge_error, min_pairwise_distance, procrustes_error


@dataclass
class ConvergenceWatch:
    """Tracks whether the max edge error has stayed under ``tol`` for ``hold_sec``.

    ``since`` is the time the error last went (and stayed) under the tolerance.
    """

    tol: float
    hold_sec: float
    since: float | None = field(default=None)

    def update(self, t: float, error: float) -> bool:
        if not error < self.tol:  # NaN included
            self.since = None
        elif self.since is None:
            self.since = t
        return self.since is not None and t - self.since >= self.hold_sec


def summarize(
    times: np.ndarray, positions: np.ndarray, distances: np.ndarray, target: np.ndarray, tol: float, hold_sec: float
) -> dict:
    """Metrics of a run from samples ``times`` (T,) and ``positions`` (T, N, 2).

    Convergence time is when the max edge error went under ``tol`` for good, provided
    it then stayed there for ``hold_sec``; None otherwise.
    """
    errors = np.array([max_edge_error(p, distances) for p in positions])
    watch = ConvergenceWatch(tol, hold_sec)
    converged = False
    for t, e in zip(times, errors, strict=True):
        converged = watch.update(float(t), float(e))
    return {
        "converged": bool(converged),
        "initial_max_edge_error_m": float(errors[0]),
        "final_max_edge_error_m": float(errors[-1]),
        "final_edge_errors_m": edge_errors(positions[-1], distances).tolist(),
        "convergence_time_s": float(watch.since - times[0]) if converged else None,
        "min_pairwise_distance_m": float(min(min_pairwise_distance(p) for p in positions)),
        "final_shape_error_procrustes_m": procrustes_error(positions[-1], target[:, :2]),
        "final_positions_m": positions[-1].tolist(),
        "sim_time_s": float(times[-1] - times[0]),
        "samples": len(times),
    }


def held_since(velocities: list[tuple[float, float]], after: float) -> float | None:
    """First time after ``after`` from which every commanded velocity was zero, or None.

    ``velocities`` holds (time, |u|) pairs in time order; None also when nothing was
    commanded after ``after`` (a silent guidance proves nothing).
    """
    later = [(t, u) for t, u in velocities if t >= after]
    if not later or later[-1][1] != 0.0:
        return None
    since = later[-1][0]
    for t, u in reversed(later):
        if u != 0.0:
            break
        since = t
    return since


def max_edge_error_series(positions: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """Absolute error of every edge over time, shape (T, E)."""
    return np.abs(np.array([edge_errors(p, distances) for p in positions]))

"""What a run achieved, computed from its recorded samples (plain numpy), and how a law
says it is judged (:class:`Convergence`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from choirbot.core.proximity import min_pairwise_distance

#: A metric of the team: positions (N, 2), or (N, 3) for a flying team, and the scenario -> a number (m).
Metric = Callable[[np.ndarray, Any], float]
#: One panel of a law's own time series: its title, unit, values (T, K) and labels (K).
Series = tuple[str, str, np.ndarray, list[str]]


@dataclass(frozen=True)
class Convergence:
    """How a law is judged: ``metric`` of the team's positions, converged once it has
    stayed under ``tolerance_m`` for ``hold_s`` of sim time. A guidance class names its
    own (``convergence = Convergence(...)``); the runner stops on it, writes it to
    ``metrics.json`` and plots it.

    :param name: what it is, in words ("max edge error"): progress lines, plots.
    :param key: its name in ``metrics.json``: ``initial_<key>`` and ``final_<key>``.
    :param metric: positions (N, 2; N, 3 for a flying team) and scenario -> m; by default the largest of
        ``components``.
    :param tolerance_m: converged under this (m).
    :param components: its parts over the team, for the plot: positions and scenario ->
        (values (K,), labels); the metric is their largest.
    :param report: more entries for ``metrics.json`` from the final positions.
    :param record_report: more entries for ``metrics.json`` from the whole record:
        times (T,), positions (T, N, 2 or 3) and scenario (what a law is judged by over its
        run: an MPC's constraints at every sample).
    :param series: the law's own time series, drawn under the metric in ``plot_file``:
        times, positions and scenario -> panels, each (title, unit, values (T, K),
        labels (K)).
    :param plot_file: the PNG of the metric over time, in the results folder.
    :param goal: where the law takes the team, as a path (K, 2) drawn on the
        trajectories plot (a row of NaN breaks it), from the final positions and the
        scenario (default: the scenario's target, moved onto the team, with the
        graph's edges).
    :param goal_label: what ``goal`` is, for the plot's legend.
    :param timed: ``metric``, ``components``, ``report`` and ``goal`` take the sim time
        (s) too, after the scenario: the law's problem moves with time (moving
        intruders). The runner calls them through :meth:`value`, :meth:`parts`,
        :meth:`final_report` and :meth:`goal_at`.
    """

    name: str
    key: str
    metric: Metric | None = None
    tolerance_m: float = 0.05
    hold_s: float = 2.0
    components: Callable[[np.ndarray, Any], tuple[np.ndarray, list[str]]] | None = None
    report: Callable[[np.ndarray, Any], dict] | None = None
    record_report: Callable[[np.ndarray, np.ndarray, Any], dict] | None = None
    series: Callable[[np.ndarray, np.ndarray, Any], list[Series]] | None = None
    plot_file: str = "convergence.png"
    goal: Callable[[np.ndarray, Any], np.ndarray] | None = None
    goal_label: str = "goal"
    timed: bool = False

    def __post_init__(self) -> None:
        if self.metric is None:
            if self.components is None:
                raise TypeError("Convergence needs a metric or components (the metric is then their largest)")
            components = self.components

            def largest(positions: np.ndarray, scenario: Any, *t: float) -> float:
                return float(np.max(components(positions, scenario, *t)[0]))

            object.__setattr__(self, "metric", largest)
        taken = ("plot.png", "trajectories.png", "min_distance.png", "commands.png", "altitude.png")
        if not self.plot_file.endswith(".png") or "/" in self.plot_file or self.plot_file in taken:
            raise ValueError(f"Convergence.plot_file must be a PNG's name other than {taken}, got {self.plot_file!r}")

    def value(self, positions: np.ndarray, scenario: Any, t: float) -> float:
        """The metric of positions (N, 2 or 3) at sim time ``t`` (s)."""
        return float(self.metric(positions, scenario, *self._at(t)))

    def parts(self, positions: np.ndarray, scenario: Any, t: float) -> tuple[np.ndarray, list[str]]:
        """The metric's components at sim time ``t``."""
        return self.components(positions, scenario, *self._at(t))

    def final_report(self, positions: np.ndarray, scenario: Any, t: float) -> dict:
        """``report``'s entries for the final positions, at sim time ``t`` (none without one)."""
        return {} if self.report is None else self.report(positions, scenario, *self._at(t))

    def goal_at(self, positions: np.ndarray, scenario: Any, t: float) -> np.ndarray:
        """``goal``'s path at sim time ``t``."""
        return np.asarray(self.goal(positions, scenario, *self._at(t)), dtype=float)

    def _at(self, t: float) -> tuple[float, ...]:
        return (float(t),) if self.timed else ()


@dataclass
class ConvergenceWatch:
    """Tracks whether an error has stayed under ``tol`` for ``hold_sec``.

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


def procrustes_error(positions: np.ndarray, target: np.ndarray) -> float:
    """Shape error after the best rotation and translation of the target onto the team.

    Reflections are allowed too: a distance-based law cannot tell a shape from its
    mirror image. Returns the largest per-robot residual (m).
    """
    p = positions - positions.mean(axis=0)
    q = target - target.mean(axis=0)
    u, _, vt = np.linalg.svd(q.T @ p)
    aligned = q @ (u @ vt)
    return float(np.max(np.linalg.norm(aligned - p, axis=1)))


def align_target(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The target shape moved (rotation, reflection, translation) onto the team."""
    mean = positions.mean(axis=0)
    q = target - target.mean(axis=0)
    u, _, vt = np.linalg.svd(q.T @ (positions - mean))
    return q @ (u @ vt) + mean


def _span(start: float, end: float) -> float:
    """Seconds from ``start`` to ``end``, two stamps of nanosecond resolution: rounded to
    the nanosecond, so 12.45 s of steps reads 12.45 and not 12.450000000000001."""
    return round(float(end - start), 9)


def summarize(
    times: np.ndarray,
    positions: np.ndarray,
    scenario: Any,
    convergence: Convergence | None,
    tol: float | None = None,
    hold_sec: float | None = None,
) -> dict:
    """Metrics of a run from samples ``times`` (T,) and ``positions`` (T, N, 2 or 3).

    With a convergence metric: its initial and final values, and the convergence time
    (when the metric went under ``tol`` for good, provided it then stayed there for
    ``hold_sec``; None otherwise), and what its ``report`` and ``record_report`` add.
    """
    out: dict = {}
    if convergence is not None:
        tol = convergence.tolerance_m if tol is None else tol
        hold_sec = convergence.hold_s if hold_sec is None else hold_sec
        errors = np.array([convergence.value(p, scenario, t) for p, t in zip(positions, times, strict=True)])
        watch = ConvergenceWatch(tol, hold_sec)
        converged = False
        for t, e in zip(times, errors, strict=True):
            converged = watch.update(float(t), float(e))
        out["converged"] = bool(converged)
        out[f"initial_{convergence.key}"] = float(errors[0])
        out[f"final_{convergence.key}"] = float(errors[-1])
        out.update(convergence.final_report(positions[-1], scenario, times[-1]))
        if convergence.record_report is not None:
            out.update(convergence.record_report(times, positions, scenario))
        out["convergence_time_s"] = _span(times[0], watch.since) if converged else None
    out["min_pairwise_distance_m"] = float(min(min_pairwise_distance(p) for p in positions))
    out.update(final_positions_m=positions[-1].tolist(), sim_time_s=_span(times[0], times[-1]), samples=len(times))
    return out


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


def at_rest_since(
    times: np.ndarray, positions: np.ndarray, after: float, radius_m: float = 0.01, for_s: float = 1.0
) -> float | None:
    """First sample time after ``after`` from which a robot stays within ``radius_m`` of
    where it is then, to the end of the record and for at least ``for_s``: when it came
    to rest, judged from positions alone (noisy ones too: motion capture's), or None.

    :param positions: (T, 2), one row per time in ``times`` (T,).
    """
    times = np.asarray(times)
    later = np.flatnonzero((times >= after) & (times <= times[-1] - for_s))
    for k in later:
        if np.all(np.linalg.norm(positions[k:] - positions[k], axis=1) <= radius_m):
            return float(times[k])
    return None


def contacts_until(runs: dict[str, list[list[int]]], tick_ns: int, end_ns: int) -> dict[str, int]:
    """The contacts of a run that ended at sim time ``end_ns``, from each pair's runs of
    consecutive ticks in contact ([first, last]; tick k ends at ``k * tick_ns``): clock
    steps with any contact, pairs in contact summed over steps, and pairs that touched.
    What a simulator did after the run's end is not the run's."""
    last = end_ns // tick_ns
    steps: set[int] = set()
    pair_steps, pairs = 0, 0
    for pair_runs in runs.values():
        ticks = [k for first, end in pair_runs for k in range(first, min(end, last) + 1)]
        steps.update(ticks)
        pair_steps += len(ticks)
        pairs += bool(ticks)
    return {"steps": len(steps), "pair_steps": pair_steps, "pairs": pairs}

"""What every live view and video draws of a team at one instant (plain numpy): its
robots, the graph's edges coloured by their error, where the law takes the team, and
the law's metric. The pybullet window, the Foxglove server, the RViz markers and the
video all draw a :class:`TeamView`, so they show the same thing."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from choirbot.core.graphs import edges
from choirbot.core.metrics import Convergence, align_target
from choirbot.core.recording import positions_of

#: Colours (r, g, b in 0..1) of an edge at no error and far off it.
GOOD, FAR = np.array([0.1, 0.7, 0.2]), np.array([0.85, 0.1, 0.1])
#: An edge of a graph whose law names no desired distances.
NEUTRAL = (0.5, 0.5, 0.5)
#: An edge is drawn fully red at this many tolerances of error.
RED_AT_TOLERANCES = 10.0


@dataclass(frozen=True)
class TeamView:
    """The team at time ``t``: its sample's stamp (s), ``elapsed`` s after the run started.

    :param positions: (N, 2) in the world frame (m).
    :param yaws: (N,) headings (rad).
    :param edges: the graph's undirected edges (i < j).
    :param edge_errors: (E,) each edge's length minus its desired length (m), the
        target's, or None when the law has no desired lengths: no target, or a goal of
        its own (a bearing formation's scale, a containment's hull).
    :param target: (K, 2) where the law takes the team (the target moved onto the team,
        or the law's goal), or None.
    :param heights: a flying team's heights (N,) and its target's (K,), m; None for a
        team in the plane (seen from above, as everything else here).
    :param metric_name: the law's convergence metric in words, or None.
    :param metric: its value (m), or None.
    :param tol: its tolerance (m), or None.
    """

    t: float
    elapsed: float
    positions: np.ndarray
    yaws: np.ndarray
    edges: list[tuple[int, int]]
    edge_errors: np.ndarray | None
    target: np.ndarray | None
    metric_name: str | None
    metric: float | None
    tol: float | None
    heights: np.ndarray | None = None
    target_heights: np.ndarray | None = None

    def caption(self) -> str:
        """Time into the run, and the law's metric against its tolerance."""
        text = f"t = {self.elapsed:5.1f} s"
        if self.metric is None:
            return text
        return f"{text}   {self.metric_name} {self.metric:.3f} m (tol {self.tol:g} m)"

    @property
    def target_points(self) -> np.ndarray:
        """The target's points (K', 2) without the NaN rows that break it into pieces."""
        return self._target_points()[:, :2]

    @property
    def target_points_3d(self) -> np.ndarray:
        """The same in 3-D (K', 3): at their heights, or on the floor."""
        return self._target_points()

    def _target_points(self) -> np.ndarray:
        if self.target is None:
            return np.empty((0, 3))
        z = self.target_heights if self.target_heights is not None else np.zeros(len(self.target))
        points = np.column_stack([self.target, z])
        return points[np.isfinite(points).all(axis=1)]

    @property
    def positions_3d(self) -> np.ndarray:
        """The robots (N, 3): at their heights, or on the floor."""
        z = self.heights if self.heights is not None else np.zeros(len(self.positions))
        return np.column_stack([self.positions, z])

    def edge_colours(self) -> list[tuple[float, float, float]]:
        """One colour per edge: green at no error shading to red at
        :data:`RED_AT_TOLERANCES` tolerances (grey without desired lengths)."""
        if self.edge_errors is None:
            return [NEUTRAL] * len(self.edges)
        return [tuple(c) for c in error_colours(self.edge_errors, self.tol).tolist()]


def error_colours(errors: np.ndarray, tol: float | None) -> np.ndarray:
    """Errors' colours (E, 3): :data:`GOOD` at none, towards :data:`FAR` (NaN: far)."""
    scale = (tol or 0.05) * RED_AT_TOLERANCES
    e = np.abs(np.asarray(errors, dtype=float))
    s = np.where(np.isfinite(e), np.clip(e / scale, 0.0, 1.0), 1.0)[:, None]
    return (1 - s) * GOOD + s * FAR


def team_view(t: float, states: np.ndarray, scenario: Any, convergence: Convergence | None,
              tol: float | None, start: float = 0.0) -> TeamView:  # fmt: skip
    """The view of one sample, stamped ``t`` (s; the run started at ``start``):
    ``states`` (N, >= 3: x, y, yaw, ...) of ``scenario``'s team, judged by the law's
    ``convergence`` (None if it names none) at ``tol``."""
    positions = np.asarray(states)[:, :2]  # drawn from above
    judged = positions_of(states, scenario.model.dims)  # what the law's metric takes
    pairs = edges(scenario.adjacency)
    errors = target = None
    if convergence is not None and convergence.goal is not None:
        target = convergence.goal_at(judged, scenario, t)
    elif scenario.target is not None:  # a shape up to where it is: its lengths are the law's
        desired = scenario.target[:, : judged.shape[1]]
        target = align_target(judged, desired)  # moved onto the team in its own dimensions
        errors = np.array([np.linalg.norm(judged[i] - judged[j]) - np.linalg.norm(desired[i] - desired[j])
                           for i, j in pairs])  # fmt: skip
    metric = None if convergence is None else convergence.value(judged, scenario, t)
    return TeamView(
        t=float(t),
        elapsed=float(t - start),
        positions=positions.copy(),
        yaws=np.asarray(states)[:, 2].copy(),
        edges=pairs,
        edge_errors=errors,
        target=None if target is None else target[:, :2].copy(),
        metric_name=None if convergence is None else convergence.name,
        metric=metric,
        tol=tol,
        heights=judged[:, 2].copy() if judged.shape[1] == 3 else None,
        target_heights=target[:, 2].copy() if target is not None and target.shape[1] == 3 else None,
    )

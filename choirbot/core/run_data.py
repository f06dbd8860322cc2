"""A run's samples with what judges them: what the plots and the video draw."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from choirbot.core.metrics import Convergence
from choirbot.core.recording import positions_of
from choirbot.core.scenario import Scenario
from choirbot.core.task_metrics import TaskMark


@dataclass
class RunData:
    """Samples ``times`` (T,) and ``states`` (T, N, 7: :data:`~choirbot.core.recording.STATE_COLUMNS`), the scenario
    (graph, target, robot model), the law's convergence metric (None if it names none)
    and the run's tolerance; a task assignment's tasks (:class:`TaskMark`)."""

    times: np.ndarray
    states: np.ndarray
    scenario: Scenario
    convergence: Convergence | None
    tol: float | None
    tasks: tuple[TaskMark, ...] = ()

    @property
    def positions(self) -> np.ndarray:
        """Every robot's position (T, N, 2), or (T, N, 3) for a flying team."""
        return positions_of(self.states, self.scenario.model.dims)

    @property
    def t(self) -> np.ndarray:
        return self.times - self.times[0]

    @property
    def collision_m(self) -> float:
        """Two robots closer than this (m) touch: twice the footprint's radius."""
        return 2 * self.scenario.model.footprint_radius

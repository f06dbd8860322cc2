"""Distance-based formation control: the seed's law, as a guidance class."""

from __future__ import annotations

from typing import Any

import numpy as np

from choirbot.core.formation import (
    edge_errors,
    formation_velocity,
    max_edge_error,
    rigidity,
    rigidity_line,
    target_distances,
    validate_distances,
)
from choirbot.core.graphs import edges
from choirbot.core.metrics import Convergence, procrustes_error
from choirbot.core.parameters import LawParameter
from choirbot.errors import ParameterError
from choirbot.guidance.distributed_control import DistributedControlGuidance


def _edge_errors(positions: np.ndarray, scenario: Any) -> tuple[np.ndarray, list[str]]:
    weights = scenario.parameter("weights")
    return np.abs(edge_errors(positions, weights)), [f"{i}-{j}" for i, j in edges(weights)]


def _report(positions: np.ndarray, scenario: Any) -> dict:
    """Every edge's error; with a target, the shape error once the target is moved onto the team."""
    report = {"final_edge_errors_m": edge_errors(positions, scenario.parameter("weights")).tolist()}
    if scenario.target is not None:
        report["final_shape_error_procrustes_m"] = procrustes_error(positions, scenario.target[:, : positions.shape[1]])
    return report


class FormationControlGuidance(DistributedControlGuidance):
    """Distance-based formation control (see :func:`choirbot.core.formation.formation_velocity`):
    ``u_i = gain * sum_j (|x_j - x_i|^2 - d_ij^2) (x_j - x_i)``.

    Parameters: ``gain`` (the constructor's ``gain`` is its default) and ``weights``:
    per agent its row of the desired-distance matrix (N floats, m; entry j is d_ij,
    positive for every in-neighbour). A scenario gives the whole N x N matrix, or none:
    then the distances between its target's positions on the graph's edges.
    """

    gain = LawParameter(0.1, "formation control gain (1/(m^2 s))", positive=True)
    weights = LawParameter(
        kind="floats",
        per_agent=True,
        length="N",
        description="desired distance to each agent (m)",
        derive=target_distances,
        check=lambda value, scenario: validate_distances(scenario.adjacency, np.asarray(value, dtype=float)),
    )
    convergence = Convergence(
        name="max edge error",
        key="max_edge_error_m",
        metric=lambda positions, scenario: max_edge_error(positions, scenario.parameter("weights")),
        tolerance_m=0.05,
        hold_s=2.0,
        components=_edge_errors,
        report=_report,
        plot_file="edge_errors.png",
    )

    def __init__(
        self,
        update_frequency: float,
        gain: float = 0.1,
        pos_handler: str | None = None,
        pos_topic: str | None = None,
        **node_kwargs: Any,
    ) -> None:
        super().__init__(update_frequency, pos_handler, pos_topic, law_defaults={"gain": float(gain)}, **node_kwargs)
        self._check_weights()

    @property
    def formation_control_gain(self) -> float:
        """The seed's name for ``gain``."""
        return self.gain

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        return formation_velocity(self.current_pose.position, neigh_data, self.weights, self.gain)

    @classmethod
    def scenario_notes(cls, scenario: Any) -> tuple[list[str], dict]:
        """Whether the target is infinitesimally rigid for the graph (see
        :func:`choirbot.core.formation.rigidity`)."""
        if scenario.target is None:
            return [], {}
        rigid = rigidity(scenario.target, scenario.parameter("weights"), scenario.model.dims)
        return [rigidity_line(rigid, scenario.model.dims)], {"rigidity": rigid}

    def _check_weights(self) -> None:
        name = self.get_fully_qualified_name()
        if len(self.weights) != self.n_agents:
            raise ParameterError(
                f"{name}: parameter 'weights' must hold N = {self.n_agents} distances, got {len(self.weights)}"
            )
        for j in self.in_neighbors:
            if not np.isfinite(self.weights[j]) or self.weights[j] <= 0:
                raise ParameterError(
                    f"{name}: parameter 'weights' entry {j} (desired distance to neighbour {j}) must be a "
                    f"positive number of metres, got {self.weights[j]}"
                )

"""Guidance for distributed control laws: exchange positions, compute, publish."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.parameter import Parameter

from ..errors import ParameterError
from ..formation import formation_velocity
from ..params import declare, require_positive
from ..qos import PUBLISHER_DEPTH
from ..spin import log_published
from .guidance import Guidance


class DistributedControlGuidance(Guidance):
    """At ``update_frequency``: exchange positions, ``evaluate_velocity``, ``send_input``.

    Subclasses implement :meth:`evaluate_velocity`. A round waits at most
    ``exchange_timeout_periods`` control periods (ROS parameter, default 10; wall time).
    While any in-neighbour's data for the current round is missing the agent commands
    zero (it holds rather than act on stale positions), says so once, and resumes by
    itself when the data return.

    :param update_frequency: control rate (Hz), on the node's clock (sim time when
        ``use_sim_time`` is set); the default of the ROS parameter ``update_frequency``.
    :param input_topic: where the velocity is published (geometry_msgs/Vector3).
    """

    def __init__(
        self,
        update_frequency: float,
        pos_handler: str | None = None,
        pos_topic: str | None = None,
        input_topic: str = "velocity",
        **node_kwargs: Any,
    ) -> None:
        super().__init__(pos_handler, pos_topic, **node_kwargs)
        self.update_frequency: float = require_positive(
            self, "update_frequency", declare(self, "update_frequency", float(update_frequency), "control rate (Hz)")
        )
        periods = require_positive(
            self,
            "exchange_timeout_periods",
            declare(self, "exchange_timeout_periods", 10.0, "longest wait for neighbours, in control periods"),
        )
        self.communicator.timeout_sec = periods / self.update_frequency
        self.communicator.expected_shape = (3,)  # positions
        self._period_ns = round(1e9 / self.update_frequency)
        self.publisher_ = self.create_publisher(Vector3, input_topic, PUBLISHER_DEPTH)
        self.published: Counter[str] = Counter()
        self.holding: set[int] = set()
        self.timer = self.create_timer(1.0 / self.update_frequency, self.control)
        self.get_logger().info(f"Guidance {self.agent_id} started")

    def control(self) -> None:
        if self.current_pose.position is None:
            return
        # The round is the tick of the shared clock, the same number at every agent.
        now_ns = self.get_clock().now().nanoseconds
        round_number = (now_ns + self._period_ns // 2) // self._period_ns
        data = self.communicator.neighbors_exchange(
            self.current_pose.position, self.in_neighbors, self.out_neighbors, True, round_number=round_number
        )
        missing = set(self.in_neighbors) - set(data)
        if missing != self.holding:
            self._report_holding(missing)
        if missing:
            self.send_input(np.zeros(3))
            return
        self.send_input(self.evaluate_velocity(data))

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        """Velocity (3,) in m/s from ``{j: position_j}``; implemented by subclasses."""
        raise NotImplementedError

    def destroy_node(self) -> None:
        if hasattr(self, "published"):
            log_published(self, self.published + self.communicator.published)
        super().destroy_node()

    def send_input(self, u: np.ndarray) -> None:
        if not np.all(np.isfinite(u)):
            self.get_logger().error(f"law returned a non-finite velocity {u}; commanding zero")
            u = np.zeros(3)
        self.publisher_.publish(Vector3(x=float(u[0]), y=float(u[1]), z=float(u[2])))
        self.published[self.publisher_.topic_name] += 1

    def _report_holding(self, missing: set[int]) -> None:
        lost, back = missing - self.holding, self.holding - missing
        if lost:
            self.get_logger().warning(f"no data from neighbours {sorted(lost)}: holding position")
        if back:
            self.get_logger().info(f"neighbours {sorted(back)} are back")
        if not missing:
            self.get_logger().info("all neighbours present: resuming")
        self.holding = missing


class FormationControlGuidance(DistributedControlGuidance):
    """Distance-based formation control (see :func:`choirbot.formation.formation_velocity`).

    ROS parameter ``weights``: this agent's row of the desired-distance matrix
    (list of N floats, m; entry j is d_ij, positive for every in-neighbour); ``gain``
    (the constructor's ``gain`` is its default).
    """

    def __init__(
        self,
        update_frequency: float,
        gain: float = 0.1,
        pos_handler: str | None = None,
        pos_topic: str | None = None,
        **node_kwargs: Any,
    ) -> None:
        super().__init__(update_frequency, pos_handler, pos_topic, **node_kwargs)
        self.formation_control_gain: float = require_positive(
            self, "gain", declare(self, "gain", float(gain), "formation control gain (1/(m^2 s))")
        )
        self.weights = np.array(
            declare(self, "weights", Parameter.Type.DOUBLE_ARRAY, "desired distance to each agent (m)", read_only=True)
        )
        self._check_weights()

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        return formation_velocity(self.current_pose.position, neigh_data, self.weights, self.formation_control_gain)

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

"""Guidance for distributed control laws: exchange positions, compute, publish."""

from __future__ import annotations

import math
import time
from collections import Counter
from typing import Any

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter

from choirbot.communicator import MAX_ROUND_LEAD_SEC
from choirbot.core.formation import formation_velocity
from choirbot.errors import ParameterError
from choirbot.guidance.guidance import Guidance
from choirbot.ros.params import declare, require_positive
from choirbot.ros.qos import OVERRIDABLE, PUBLISHER_DEPTH, publish_counted
from choirbot.ros.spin import log_published


class DistributedControlGuidance(Guidance):
    """At ``update_frequency``: exchange positions, ``evaluate_velocity``, ``send_input``.

    Subclasses implement :meth:`evaluate_velocity`. A round waits at most
    ``exchange_timeout_sec`` (ROS parameter, wall seconds; default 10 control periods).
    While any in-neighbour's data for the current round is missing the agent commands
    zero (it holds rather than act on stale positions), says so once, and resumes by
    itself when the data return.

    With ``lockstep`` (see :class:`~choirbot.guidance.Guidance`) there is no timer: each
    odometry message starts the round its stamp falls on, so every agent computes round
    k from the positions of the simulator's step k (see :mod:`sim_bridge.simulator`;
    its clock rate must be ``update_frequency``), and the round completes when the last
    neighbour's data arrive, without blocking the executor.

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
        self.communicator.timeout_sec = require_positive(
            self,
            "exchange_timeout_sec",
            declare(self, "exchange_timeout_sec", 10.0 / self.update_frequency, "longest wait for neighbours (wall s)"),
        )
        self.communicator.expected_shape = (3,)  # positions
        self.communicator.max_round_lead = math.ceil(MAX_ROUND_LEAD_SEC * self.update_frequency)
        self._period_ns = round(1e9 / self.update_frequency)
        self._last_round: int | None = None
        self.publisher_ = self.create_publisher(
            Vector3, input_topic, PUBLISHER_DEPTH, qos_overriding_options=OVERRIDABLE
        )
        self.published: Counter[str] = Counter()
        self.holding: set[int] = set()
        self._open_since: float | None = None  # lockstep: wall time the open round started
        if self.lockstep:
            self.communicator.on_receive = lambda: self._collect(final=False)
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(min(0.1, self.communicator.timeout_sec / 4), self._check_timeout, clock=steady)
        else:
            self.timer = self.create_timer(1.0 / self.update_frequency, self.control)
        self.get_logger().info(f"Guidance {self.agent_id} started" + (" (lockstep)" if self.lockstep else ""))

    def control(self) -> None:
        """One round on the timer: a blocking exchange at the node's clock."""
        round_number = self._new_round(self.get_clock().now().nanoseconds)
        if round_number is not None:
            data = self.communicator.neighbors_exchange(
                self.current_pose.position, self.in_neighbors, self.out_neighbors, True, round_number=round_number
            )
            self._act(data)

    def on_pose(self) -> None:
        """Lockstep: a new odometry message opens the round its stamp falls on."""
        round_number = self._new_round(self.current_pose.stamp_ns) if self.lockstep else None
        if round_number is not None:
            self.communicator.neighbors_send(
                self.current_pose.position,
                self.out_neighbors,
                True,
                round_number=round_number,
                stamp_ns=self.current_pose.stamp_ns,
            )
            self._open_since = time.monotonic()
            self._collect(final=False)

    def _collect(self, final: bool) -> None:
        """Lockstep: close the open round once its data are in (or ``final``: the wait ran out)."""
        if self._open_since is None:
            return
        data = self.communicator.round_result(self.in_neighbors, final)
        if data is not None:
            self._open_since = None
            self._act(data)

    def _check_timeout(self) -> None:
        if self._open_since is not None and time.monotonic() - self._open_since > self.communicator.timeout_sec:
            self._collect(final=True)

    def _new_round(self, now_ns: int) -> int | None:
        """The round at sim time ``now_ns`` (the tick of the shared clock, the same number
        at every agent), or None when there is no pose yet or the round is done."""
        if self.current_pose.position is None:
            return None
        round_number = (now_ns + self._period_ns // 2) // self._period_ns
        if round_number == self._last_round:
            return None  # odometry faster than the control rate, or a repeated tick
        self._last_round = round_number
        return round_number

    def _act(self, data: dict[int, np.ndarray]) -> None:
        """Command the law's velocity, or zero while any neighbour's data are missing."""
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
        publish_counted(  # in lockstep the first command must reach the controller
            self.publisher_,
            Vector3(x=float(u[0]), y=float(u[1]), z=float(u[2])),
            self.published,
            first_readers=int(self.lockstep),
            timeout_sec=self.communicator.timeout_sec,
        )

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
    """Distance-based formation control (see :func:`choirbot.core.formation.formation_velocity`).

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

"""A node that watches a team's odometry and records it on the sim clock."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import Vector3
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from .unicycle import yaw_from_quaternion


def odometry_state(msg: Odometry) -> tuple[float, float, float, float, float]:
    """A robot's (x, y, yaw, v, w) from its odometry: the columns of every recording."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w), msg.twist.twist.linear.x, msg.twist.twist.angular.z


@dataclass
class Recording:
    """Samples of every robot: ``times`` (T,), ``states`` (T, N, 5) as x, y, yaw, v, w."""

    times: list[float] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.times), np.array(self.states).reshape(len(self.times), -1, 5)


class TeamMonitor(Node):
    """Subscribes ``/<ns>/odom`` of each robot and samples the team at ``sample_rate_hz``.

    It runs on sim time, so samples are evenly spaced in the simulation's seconds.
    """

    def __init__(
        self, namespaces: list[str], sample_rate_hz: float = 20.0, *, record_velocities: bool = False, **node_kwargs
    ) -> None:
        overrides = [Parameter("use_sim_time", value=True)]
        super().__init__("run_monitor", parameter_overrides=overrides, **node_kwargs)
        self.namespaces = namespaces
        self.latest = np.full((len(namespaces), 5), np.nan)
        self.recording = Recording()
        self.new_samples = 0
        #: Per agent, (sim time, |velocity|) of every message on its guidance's ``velocity``
        #: (only with ``record_velocities``: it costs a message per agent per control tick).
        self.velocities: list[list[tuple[float, float]]] = [[] for _ in namespaces]
        self.records_velocities = record_velocities
        for i, ns in enumerate(namespaces):
            self.create_subscription(Odometry, f"/{ns}/odom", lambda msg, i=i: self._on_odom(i, msg), 10)
            if record_velocities:
                self.create_subscription(Vector3, f"/{ns}/velocity", lambda msg, i=i: self._on_velocity(i, msg), 10)
        self.create_timer(1.0 / sample_rate_hz, self._sample)

    @property
    def sim_time(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, i: int, msg: Odometry) -> None:
        self.latest[i] = odometry_state(msg)

    def _on_velocity(self, i: int, msg: Vector3) -> None:
        self.velocities[i].append((self.sim_time, float(np.linalg.norm([msg.x, msg.y, msg.z]))))

    def _sample(self) -> None:
        if np.isnan(self.latest).any():
            return
        self.recording.times.append(self.sim_time)
        self.recording.states.append(self.latest.copy())
        self.new_samples += 1

"""A node that watches a team's odometry and records it on the sim clock."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import Vector3
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter

from .node import LeanNode
from .pose import read_odometry
from .qos import PUBLISHER_DEPTH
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


class TeamMonitor(LeanNode):
    """Subscribes ``/<ns>/odom`` of each robot and records the team at ``sample_rate_hz``.

    A sample is the odometry of every robot with one stamp (the simulator publishes
    them together): the first complete stamp of each sample period of sim time, so a
    recording depends only on the stamps, not on when messages arrive (or on whether
    the first ones were missed while discovery settled).
    It reads every robot's odometry at every step, serialized (see
    :func:`~choirbot.pose.read_odometry`).
    """

    def __init__(
        self, namespaces: list[str], sample_rate_hz: float = 20.0, *, record_velocities: bool = False, **node_kwargs
    ) -> None:
        overrides = [Parameter("use_sim_time", value=True)]
        super().__init__("run_monitor", parameter_overrides=overrides, **node_kwargs)
        self.namespaces = namespaces
        self.recording = Recording()
        self._period_ns = round(1e9 / sample_rate_hz)
        self._pending: dict[int, np.ndarray] = {}  # stamp -> states, while robots of that stamp are missing
        self._last_period: int | None = None
        self.new_samples = 0
        #: Per agent, (sim time, |velocity|) of every message on its guidance's ``velocity``
        #: (only with ``record_velocities``: it costs a message per agent per control tick).
        self.velocities: list[list[tuple[float, float]]] = [[] for _ in namespaces]
        self.records_velocities = record_velocities
        for i, ns in enumerate(namespaces):
            self.create_subscription(
                Odometry, f"/{ns}/odom", lambda msg, i=i: self._on_odom(i, msg), PUBLISHER_DEPTH, raw=True
            )
            if record_velocities:
                self.create_subscription(
                    Vector3, f"/{ns}/velocity", lambda msg, i=i: self._on_velocity(i, msg), PUBLISHER_DEPTH
                )

    @property
    def sim_time(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, i: int, data: bytes) -> None:
        stamp, values = read_odometry(data)
        if self._last_period is not None and stamp // self._period_ns <= self._last_period:
            return  # this sample period has its sample (or the stamp is older)
        if stamp not in self._pending and len(self._pending) >= 100:  # a robot stopped reporting: forget old stamps
            del self._pending[min(self._pending)]
        states = self._pending.setdefault(stamp, np.full((len(self.namespaces), 5), np.nan))
        states[i] = (*values[0:2], yaw_from_quaternion(*values[3:7]), values[7], values[12])
        if np.isnan(states).any():
            return
        self._last_period = stamp // self._period_ns
        self.recording.times.append(stamp * 1e-9)
        self.recording.states.append(states)
        self.new_samples += 1
        self._pending = {t: s for t, s in self._pending.items() if t > stamp}

    def _on_velocity(self, i: int, msg: Vector3) -> None:
        self.velocities[i].append((self.sim_time, float(np.linalg.norm([msg.x, msg.y, msg.z]))))

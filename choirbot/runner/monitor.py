"""A node that watches a team's odometry (or motion capture) and records it by its
stamps (sim time)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import PoseStamped, Vector3
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data

from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.ros.node import LeanNode
from choirbot.ros.pose import MOCAP_TOPIC, PoseDifferentiator, read_odometry
from choirbot.ros.qos import PUBLISHER_DEPTH


def odometry_state(data: bytes, holonomic: bool = False) -> tuple[int, tuple[float, float, float, float, float]]:
    """A robot's stamp (ns) and (x, y, yaw, v, w), the columns of every recording, from
    its serialized odometry: v is the forward speed (twist.linear.x), or, for a
    ``holonomic`` robot (an integrator), its speed |twist.linear|."""
    return _state(*read_odometry(data), holonomic)


def mocap_state(differ: PoseDifferentiator, msg: PoseStamped, holonomic: bool = False) -> tuple[int, tuple]:
    """As :func:`odometry_state`, from a motion-capture pose (velocities from the poses)."""
    return _state(*differ.update(msg), holonomic)


def _state(stamp: int, v: np.ndarray, holonomic: bool) -> tuple[int, tuple[float, float, float, float, float]]:
    speed = float(np.hypot(v[7], v[8])) if holonomic else v[7]
    return stamp, (v[0], v[1], yaw_from_quaternion(*v[3:7]), speed, v[12])


@dataclass
class Recording:
    """Samples of every robot: ``times`` (T,), ``states`` (T, N, 5) as x, y, yaw, v, w.

    :meth:`add` takes the robots' states one by one; a sample is the states of every
    robot with one stamp (the simulator publishes them together), the first complete
    stamp of each ``period_ns`` of sim time. So a recording depends only on the stamps,
    not on when messages arrive (or on whether the first ones were missed while
    discovery settled).
    """

    n: int
    period_ns: int
    times: list[float] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)
    _pending: dict[int, np.ndarray] = field(default_factory=dict)  # stamp -> states, robots missing
    _last_period: int | None = None

    def add(self, i: int, stamp_ns: int, state: tuple) -> bool:
        """Robot ``i``'s state at ``stamp_ns``; whether it completed a sample."""
        if self._last_period is not None and stamp_ns // self.period_ns <= self._last_period:
            return False  # this sample period has its sample (or the stamp is older)
        if stamp_ns not in self._pending and len(self._pending) >= 100:  # a robot went silent: forget old stamps
            del self._pending[min(self._pending)]
        states = self._pending.setdefault(stamp_ns, np.full((self.n, 5), np.nan))
        states[i] = state
        if np.isnan(states).any():
            return False
        self._last_period = stamp_ns // self.period_ns
        self.times.append(stamp_ns * 1e-9)
        self.states.append(states)
        self._pending = {t: s for t, s in self._pending.items() if t > stamp_ns}
        return True

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.times), np.array(self.states).reshape(len(self.times), -1, 5)


class TeamMonitor(LeanNode):
    """Subscribes ``/<ns>/odom`` of each robot (serialized, see
    :func:`~choirbot.ros.pose.read_odometry`: it reads every robot at every step), or
    with ``mocap`` each robot's motion capture (as vrpn_mocap publishes it: a rehearsal's
    robots have odometry in frames of their own), and records the team at
    ``sample_rate_hz`` of sim time (see :class:`Recording`).

    With ``record_inputs`` (a topic: ``velocity`` or ``acceleration``) it also logs
    every guidance's input. A lockstep guidance publishes one per step, the n-th for
    step n, so each is timed by its count times ``step_period_s``: timed by arrival, a
    monitor running behind would time them late. Guidance on timers (``step_period_s``
    None) are timed by the latest pose stamp when their input arrives.
    """

    def __init__(
        self,
        namespaces: list[str],
        sample_rate_hz: float = 20.0,
        *,
        record_inputs: str | None = None,
        step_period_s: float | None = 0.01,
        holonomic: bool = False,
        mocap: bool = False,
        **node_kwargs,
    ) -> None:
        super().__init__("run_monitor", **node_kwargs)
        self.namespaces = namespaces
        self.recording = Recording(len(namespaces), round(1e9 / sample_rate_hz))
        self.new_samples = 0
        #: Per agent, (sim time, |u|) of every input its guidance published (only with
        #: ``record_inputs``: it costs a message per agent per control tick).
        self.inputs: list[list[tuple[float, float]]] = [[] for _ in namespaces]
        self.records_inputs = record_inputs
        self.step_period_s = step_period_s
        self.holonomic = holonomic  # robots that move sideways: v is their speed (odometry_state)
        #: Per robot, the stamp (ns) of the latest odometry received.
        self.latest_stamp_ns: list[int] = [-1] * len(namespaces)
        self.mocap = mocap
        for i, ns in enumerate(namespaces):
            if mocap:
                differ = PoseDifferentiator()
                self.create_subscription(
                    PoseStamped,
                    self.pose_topic(ns),
                    lambda msg, i=i, differ=differ: self._on_state(i, *mocap_state(differ, msg, holonomic)),
                    qos_profile_sensor_data,
                )
            else:
                self.create_subscription(
                    Odometry, self.pose_topic(ns), lambda msg, i=i: self._on_odom(i, msg), PUBLISHER_DEPTH, raw=True
                )
            if record_inputs:
                self.create_subscription(
                    Vector3, f"/{ns}/{record_inputs}", lambda msg, i=i: self._on_input(i, msg), PUBLISHER_DEPTH
                )

    def pose_topic(self, ns: str) -> str:
        """Where this monitor reads robot ``ns``'s pose."""
        return MOCAP_TOPIC.format(name=ns) if self.mocap else f"/{ns}/odom"

    def _on_odom(self, i: int, data: bytes) -> None:
        self._on_state(i, *odometry_state(data, self.holonomic))

    def _on_state(self, i: int, stamp_ns: int, state: tuple) -> None:
        self.latest_stamp_ns[i] = max(self.latest_stamp_ns[i], stamp_ns)
        if self.recording.add(i, stamp_ns, state):
            self.new_samples += 1

    def _on_input(self, i: int, msg: Vector3) -> None:
        if self.step_period_s is None:
            t = max(self.latest_stamp_ns) * 1e-9
        else:
            t = len(self.inputs[i]) * self.step_period_s
        self.inputs[i].append((t, float(np.linalg.norm([msg.x, msg.y, msg.z]))))

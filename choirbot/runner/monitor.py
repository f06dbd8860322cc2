"""A node that watches a team (the simulator's team state, or each robot's motion
capture) and records it by its stamps (sim time)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from choirbot_interfaces.msg import TeamState
from geometry_msgs.msg import PoseStamped, Vector3
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time

from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.ros.cdr import read_odometry
from choirbot.ros.node import LeanNode
from choirbot.ros.pose import MOCAP_TOPIC, TEAM_STATE_TOPIC, PoseDifferentiator
from choirbot.ros.qos import PUBLISHER_DEPTH

#: Samples per sim second of a run's recording (trajectories.csv, the metrics, the views).
SAMPLE_RATE_HZ = 20.0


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
        if not self._wanted(stamp_ns):
            return False
        if stamp_ns not in self._pending and len(self._pending) >= 100:  # a robot went silent: forget old stamps
            del self._pending[min(self._pending)]
        states = self._pending.setdefault(stamp_ns, np.full((self.n, 5), np.nan))
        states[i] = state
        if np.isnan(states).any():
            return False
        self._pending = {t: s for t, s in self._pending.items() if t > stamp_ns}
        return self.add_team(stamp_ns, states)

    def add_team(self, stamp_ns: int, states: np.ndarray) -> bool:
        """Every robot's state (N, 5) at ``stamp_ns``; whether it made a sample."""
        if not self._wanted(stamp_ns):
            return False
        self._last_period = stamp_ns // self.period_ns
        self.times.append(stamp_ns * 1e-9)
        self.states.append(states)
        return True

    def _wanted(self, stamp_ns: int) -> bool:
        """Whether ``stamp_ns`` is in a sample period that has no sample yet (and not older)."""
        return self._last_period is None or stamp_ns // self.period_ns > self._last_period

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.times), np.array(self.states).reshape(len(self.times), -1, 5)


class TeamMonitor(LeanNode):
    """Subscribes the simulator's ``/team/state`` (one message for the whole team, at
    the simulator's ``team_state_rate_hz``: taking every robot's odometry at every step
    cost this process most of a core), or with ``mocap`` each robot's motion capture (as
    vrpn_mocap publishes it: a rehearsal is judged by what the lab sees), and records
    the team at ``sample_rate_hz`` of sim time (see :class:`Recording`).

    With ``record_inputs`` (a topic: ``velocity`` or ``acceleration``) it also logs
    every guidance's input. A lockstep guidance publishes one per step, the n-th for
    step n, so each is timed by its count times ``step_period_s``: timed by arrival, a
    monitor running behind would time them late. Guidance on timers (``step_period_s``
    None) are timed by the latest pose stamp when their input arrives.
    """

    def __init__(
        self,
        namespaces: list[str],
        sample_rate_hz: float = SAMPLE_RATE_HZ,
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
        #: Per robot, the stamp (ns) of the latest state received.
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
            if record_inputs:
                self.create_subscription(
                    Vector3, f"/{ns}/{record_inputs}", lambda msg, i=i: self._on_input(i, msg), PUBLISHER_DEPTH
                )

        if not mocap:
            self.create_subscription(TeamState, TEAM_STATE_TOPIC, self._on_team, PUBLISHER_DEPTH)
        self._order: tuple[list[str], list[int]] = ([], [])  # the latest names, and where each robot is in them

    def pose_topic(self, ns: str) -> str:
        """Where this monitor reads robot ``ns``'s pose."""
        return MOCAP_TOPIC.format(name=ns) if self.mocap else TEAM_STATE_TOPIC

    def _on_team(self, msg: TeamState) -> None:
        if msg.names != self._order[0]:
            where = {name: k for k, name in enumerate(msg.names)}
            missing = [ns for ns in self.namespaces if ns not in where]
            if missing:
                self.get_logger().warning(
                    f"{TEAM_STATE_TOPIC} lists no {missing[:5]}{'...' if len(missing) > 5 else ''}: not recorded",
                    throttle_duration_sec=5.0,
                )
                return
            self._order = (msg.names, [where[ns] for ns in self.namespaces])
        k = self._order[1]
        v, vy = np.asarray(msg.v)[k], np.asarray(msg.vy)[k]
        speed = np.hypot(v, vy) if self.holonomic else v
        states = np.column_stack([np.asarray(msg.x)[k], np.asarray(msg.y)[k], np.asarray(msg.yaw)[k], speed,
                                  np.asarray(msg.w)[k]])  # fmt: skip
        stamp_ns = Time.from_msg(msg.header.stamp).nanoseconds
        self.latest_stamp_ns = [stamp_ns] * len(self.namespaces)
        if self.recording.add_team(stamp_ns, states):
            self.new_samples += 1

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

"""The robot's pose as the guidance and controller see it, and how it is received."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.time import Time

from choirbot.core.frames import MOCAP_TOPIC, POSE_SOURCES, odometry_in_frame, velocities_between
from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.errors import ParameterError
from choirbot.ros.cdr import read_odometry
from choirbot.ros.group_states import GroupStates
from choirbot.ros.params import declare


@dataclass
class Pose:
    """Latest pose; every field is None until the first valid message arrives.

    position (3,) m, orientation quaternion (4,) as x, y, z, w, velocity (3,) m/s and
    angular (3,) rad/s in the body frame, as nav_msgs/Odometry carries them; ``stamp_ns``
    is the message's header stamp (the simulator's step, on sim time); ``received_at``
    when it arrived (``time.monotonic()``), to tell a pose source that went quiet.
    """

    position: np.ndarray | None = None
    orientation: np.ndarray | None = None
    velocity: np.ndarray | None = None
    angular: np.ndarray | None = None
    stamp_ns: int | None = None
    received_at: float | None = None

    def age(self) -> float:
        """Wall seconds since the latest pose arrived (infinite before the first)."""
        return np.inf if self.received_at is None else time.monotonic() - self.received_at

    @property
    def yaw(self) -> float:
        """Heading (rad) in the odom frame."""
        if self.orientation is None:
            raise ValueError("no pose received yet")
        return yaw_from_quaternion(*self.orientation)

    @property
    def world_velocity(self) -> np.ndarray:
        """The linear velocity (3,) in the odom frame (odometry carries it in the body frame)."""
        if self.velocity is None:
            raise ValueError("no pose received yet")
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        vx, vy, vz = self.velocity
        return np.array([c * vx - s * vy, s * vx + c * vy, vz])


#: On timers, wall seconds without a new pose after which an agent holds and its
#: controller stops the robot: they would otherwise act on where the robot was.
POSE_TIMEOUT_SEC = 0.5
_ALIASES = {"pubsub": "odom"}  # ChoiRbot's name for the odometry handler
#: The simulator's ground truth of each robot (nav_msgs/Odometry in the world frame).
GROUND_TRUTH_TOPIC = "ground_truth"
#: Where a simulator publishes every robot's state at once (choirbot_interfaces/TeamState).
TEAM_STATE_TOPIC = "/team/state"
#: ... reliable, the last 1000 kept, transient local: the runner records the run from it
#: and judges its end by it, so no sample may be lost to discovery (a reader seeing the
#: writer does not mean the writer sees the reader: a run's first samples were lost) or
#: to a reader that falls behind (1000 samples: 50 s of sim time at 20 Hz).
TEAM_STATE_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip
_RELIABILITY = {"best_effort": ReliabilityPolicy.BEST_EFFORT, "reliable": ReliabilityPolicy.RELIABLE}
#: The ROS parameters :func:`subscribe_pose` declares (a node that calls it lists them in
#: its ``ros_parameters``: :class:`~choirbot.ros.node.LeanNode`).
POSE_PARAMETERS = ("pose_source", "start_pose", "mocap_topic", "mocap_reliability")


def subscribe_pose(
    node: Node,
    dest_pose: Pose,
    default_source: str = "odom",
    odom_topic: str | None = None,
    callback: Callable[[], None] | None = None,
    states: GroupStates | None = None,
) -> Subscription | None:
    """Keep ``dest_pose`` up to date, in the team's shared frame, from the source the
    node's ROS parameters name:

    - ``pose_source``: ``odom`` (nav_msgs/Odometry on ``odom_topic``, ``odom`` by
      default; with ``start_pose`` [x, y, yaw], where the robot's odometry started in the
      shared frame, as a real robot's odometry starts at zero where it boots), ``mocap``
      (geometry_msgs/PoseStamped on ``mocap_topic``, by default vrpn_mocap's
      ``/vrpn_mocap/{name}/pose``, ``{name}`` the namespace, with QoS
      ``mocap_reliability``, ``best_effort`` as vrpn_mocap's; velocities from successive
      poses) or ``ground_truth`` (the simulator's, Odometry on ``ground_truth``).
      The default is ``default_source``.

    With ``states`` (a group's, the ``groups`` layout: :mod:`choirbot.ros.group_states`),
    a robot's odometry comes with its group's states instead, and there is no
    subscription (None).

    Messages holding NaN or inf are dropped (counted in ``node.rejected_poses`` and
    warned about, rate-limited).

    :raises ParameterError: for an unknown source, a malformed start pose or QoS.
    """
    name = node.get_fully_qualified_name()
    source = declare(node, "pose_source", _ALIASES.get(default_source, default_source), f"one of {POSE_SOURCES}")
    source = _ALIASES.get(source, source)
    if source not in POSE_SOURCES:
        raise ParameterError(f"{name}: parameter 'pose_source' must be one of {POSE_SOURCES}, got {source!r}")
    start = np.array(declare(node, "start_pose", [0.0, 0.0, 0.0], "x, y, yaw where odometry started (odom)"))
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise ParameterError(
            f"{name}: parameter 'start_pose' must be 3 finite floats (x, y, yaw), got {start.tolist()}"
        )
    mocap_topic = declare(node, "mocap_topic", MOCAP_TOPIC, "PoseStamped topic ({name}: the namespace)")
    reliability = declare(node, "mocap_reliability", "best_effort", f"one of {sorted(_RELIABILITY)}")
    if reliability not in _RELIABILITY:
        raise ParameterError(
            f"{name}: parameter 'mocap_reliability' must be one of {sorted(_RELIABILITY)}, got {reliability!r}"
        )
    node.rejected_poses = 0

    def accept(stamp_ns: int, values: np.ndarray, topic: str) -> None:
        if not np.isfinite(values).all():
            node.rejected_poses += 1
            node.get_logger().warning(
                f"dropped a pose with NaN/inf on {topic} ({node.rejected_poses} so far)", throttle_duration_sec=5.0
            )
            return
        dest_pose.position = values[0:3]
        dest_pose.orientation = values[3:7]
        dest_pose.velocity = values[7:10]
        dest_pose.angular = values[10:13]
        dest_pose.stamp_ns = stamp_ns
        dest_pose.received_at = time.monotonic()
        if callback is not None:
            callback()

    if source == "mocap":
        topic = mocap_topic.format(name=node.get_namespace().strip("/"))
        differ = PoseDifferentiator()
        qos = QoSProfile(depth=5, reliability=_RELIABILITY[reliability])
        return node.create_subscription(PoseStamped, topic, lambda msg: accept(*differ.update(msg), topic), qos)
    topic = GROUND_TRUTH_TOPIC if source == "ground_truth" else odom_topic or "odom"
    shift = source == "odom" and np.any(start != 0)
    if states is not None and source == "odom" and not shift and states.receive(topic, partial(accept, topic=topic)):
        return None  # the robot's odometry, with its group's (no subscription of its own)

    def on_odometry(data: bytes) -> None:
        stamp_ns, values = read_odometry(data)
        accept(stamp_ns, odometry_in_frame(values, start) if shift else values, topic)

    return node.create_subscription(Odometry, topic, on_odometry, 10, raw=True)


class PoseDifferentiator:
    """A pose stream (PoseStamped) as :class:`Pose` orders its 13 values, velocities
    taken from successive poses (body frame, as odometry's), over at least
    ``baseline_ns``: motion capture's millimetre noise over its 10 ms between samples
    would be a velocity noise of decimetres per second."""

    def __init__(self, baseline_ns: int = 50_000_000) -> None:
        self.baseline_ns = baseline_ns
        self._history: deque[tuple[int, float, float, float, float]] = deque()

    def update(self, msg: PoseStamped) -> tuple[int, np.ndarray]:
        p, q = msg.pose.position, msg.pose.orientation
        stamp_ns = Time.from_msg(msg.header.stamp).nanoseconds
        now = (stamp_ns, p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w), p.z)
        history = self._history
        if history and stamp_ns <= history[-1][0]:
            history.clear()  # out of order, or the clock went back: start again
        while len(history) > 1 and stamp_ns - history[1][0] >= self.baseline_ns:
            history.popleft()  # the newest pose at least a baseline old stays first
        v = velocities_between(history[0], now) if history else np.zeros(6)
        history.append(now)
        return stamp_ns, np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w, *v])


def odometry_state(data: bytes, holonomic: bool = False) -> tuple[int, tuple[float, ...]]:
    """A robot's stamp (ns) and its state as every recording holds it
    (:data:`~choirbot.core.recording.STATE_COLUMNS`), from its serialized odometry: v is
    the forward speed (twist.linear.x), or, for a ``holonomic`` robot (an integrator, a
    flyer), its horizontal speed; vz the climb rate (twist.linear.z)."""
    return _state(*read_odometry(data), holonomic)


def mocap_state(differ: PoseDifferentiator, msg: PoseStamped, holonomic: bool = False) -> tuple[int, tuple]:
    """As :func:`odometry_state`, from a motion-capture pose (velocities from the poses)."""
    return _state(*differ.update(msg), holonomic)


#: A team state message's columns, as :func:`team_states` reads them.
TEAM_STATE_COLUMNS = ("x", "y", "yaw", "v", "vy", "w", "z", "vz")


def team_states(msg, where: list[int], holonomic: bool = False) -> tuple[int, np.ndarray]:
    """The stamp (ns) and the states, as every recording holds them (one row per robot,
    :data:`~choirbot.core.recording.STATE_COLUMNS`), of the robots at ``where`` in a
    team's message (choirbot_interfaces/TeamState: each robot's numbers in columns)."""
    x, y, yaw, v, vy, w, z, vz = (np.asarray(getattr(msg, c))[where] for c in TEAM_STATE_COLUMNS)
    states = np.column_stack([x, y, yaw, np.hypot(v, vy) if holonomic else v, w, z, vz])
    return Time.from_msg(msg.header.stamp).nanoseconds, states


def _state(stamp: int, v: np.ndarray, holonomic: bool) -> tuple[int, tuple[float, ...]]:
    speed = float(np.hypot(v[7], v[8])) if holonomic else v[7]
    return stamp, (v[0], v[1], yaw_from_quaternion(*v[3:7]), speed, v[12], v[2], v[9])

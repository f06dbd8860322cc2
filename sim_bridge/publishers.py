"""What the simulator publishes of its world: ``/clock``, each robot's odometry (and
the same on ``/tf``, and its ground truth), what each robot's range sensor sees, the
whole team's state, and each group's robots' states together. Apart from the node, so
that what goes out, in which frame, is in one place; what comes in is the ports'
(:mod:`sim_bridge.ports`).
"""

from __future__ import annotations

import math
from array import array
from collections import Counter

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from choirbot_interfaces.msg import SensedRobots, TeamState
from geometry_msgs.msg import Pose, TransformStamped, Vector3
from nav_msgs.msg import Odometry
from rclpy.publisher import Publisher
from rclpy.qos import QoSDurabilityPolicy, QoSProfile
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from tf2_msgs.msg import TFMessage

from choirbot.core.frames import odometry_from_start
from choirbot.core.safety import sensed_within
from choirbot.core.unicycle import yaw_quaternion
from choirbot.ros.cdr import OdometryWriter, clock_bytes
from choirbot.ros.node import LeanNode
from choirbot.ros.pose import GROUND_TRUTH_TOPIC, TEAM_STATE_QOS, TEAM_STATE_TOPIC
from choirbot.ros.qos import OVERRIDABLE, PUBLISHER_DEPTH, publish_counted

from .mocap import WORLD_FRAME
from .options import SimulatorOptions
from .world import RobotState, World

# Late joiners get the latest time; as for every topic, PUBLISHER_DEPTH samples kept for retransmission.
CLOCK_QOS = QoSProfile(depth=PUBLISHER_DEPTH, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


def stamp(sim_time_ns: int) -> TimeMsg:
    return Time(nanoseconds=sim_time_ns).to_msg()


class Publishers:
    """The simulator's publishers on ``node``, as its ``options`` ask, each message
    counted in ``published``. Odometry is in the robot's ``odom`` frame (the world's,
    or with ``odom_from_start`` the spawn pose's, as a real robot's starts at zero),
    twist in the body frame; frames prefixed by the namespace with ``frame_prefix``. A
    robot added without ``own_topics`` (a large team's, whose state goes with its
    group's alone: :meth:`batch`) has no odometry, ground truth or transform of its own."""

    def __init__(self, node: LeanNode, world: World, options: SimulatorOptions, published: Counter[str]) -> None:
        self.node, self.world, self.options, self.published = node, world, options, published
        self._clock = node.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        self._tf = node.create_publisher(TFMessage, "/tf", PUBLISHER_DEPTH) if options.publish_tf else None
        self._team = node.create_publisher(TeamState, TEAM_STATE_TOPIC, TEAM_STATE_QOS) if options.team_every else None
        self._team_tick = -1  # the step of the latest team state
        self._odom: dict[str, Publisher] = {}
        self._truth: dict[str, Publisher] = {}
        self._sensed: dict[str, Publisher] = {}
        self._writers: dict[str, tuple[OdometryWriter, OdometryWriter]] = {}  # odom, ground truth
        self._start: dict[str, tuple[float, float, float]] = {}  # every robot's spawn pose, in spawn order
        self._groups: dict[str, tuple[Publisher, list[str]]] = {}  # by topic: its robots' states go together
        self._group_of: dict[str, str] = {}
        self._states: tuple[tuple[int, int], dict[str, RobotState]] = ((-1, 0), {})  # :meth:`states`

    def batch(self, name: str, topic: str) -> None:
        """Robot ``name``'s state goes on ``topic`` with its group's too, at every step
        (:mod:`choirbot.ros.group_states`)."""
        if topic not in self._groups:
            self._groups[topic] = (self.node.create_publisher(TeamState, topic, PUBLISHER_DEPTH), [])
        self._groups[topic][1].append(name)
        self._group_of[name] = topic

    @property
    def names(self) -> list[str]:
        """Every robot spawned, in the order it was (its own topics or not)."""
        return list(self._start)

    def __contains__(self, name: object) -> bool:
        return name in self._start

    def add(self, name: str, x: float, y: float, yaw: float, own_topics: bool = True) -> None:
        """A robot spawned at (``x``, ``y``, ``yaw``): its publishers (with
        ``own_topics``, its odometry's; with sensing, what it senses, which its safety
        filter reads, always)."""
        node, options = self.node, self.options

        def publisher(kind: type, topic: str) -> Publisher:
            return node.create_publisher(kind, f"/{name}/{topic}", PUBLISHER_DEPTH, qos_overriding_options=OVERRIDABLE)

        self._start[name] = (x, y, yaw)
        if own_topics:
            self._odom[name] = publisher(Odometry, "odom")
            child = self.frame(name, "base_footprint")
            self._writers[name] = (OdometryWriter(self.frame(name, "odom"), child), OdometryWriter(WORLD_FRAME, child))
            if options.ground_truth:
                self._truth[name] = publisher(Odometry, GROUND_TRUTH_TOPIC)
        if options.sensing_range > 0:
            self._sensed[name] = publisher(SensedRobots, "sensed_robots")

    def frame(self, name: str, frame: str) -> str:
        """A robot's frame, prefixed by its namespace with ``frame_prefix`` as a namespaced TurtleBot3's."""
        return f"{name}/{frame}" if self.options.frame_prefix else frame

    def clock(self, sim_time_ns: int) -> None:
        publish_counted(self._clock, clock_bytes(sim_time_ns), self.published)

    def states(self, sim_time_ns: int) -> dict[str, RobotState]:
        """Every robot's state at ``sim_time_ns``, read from the world once a step: the
        robots' odometry, their groups' and the team's messages all take it (a
        thousand robots' reads, twice, were a fifth of a large team's simulator)."""
        key = (sim_time_ns, len(self._start))  # a robot spawned since: read again
        if self._states[0] != key:
            self._states = (key, {name: self.world.state(name) for name in self._start})
        return self._states[1]

    def robots(self, names: list[str], sim_time_ns: int) -> None:
        """Odometry (and, with sensing, sensed robots) of ``names`` at the current step."""
        states = self.states(sim_time_ns)
        for name in names:
            if name in self._odom:
                self._publish_odom(name, states[name], sim_time_ns)
        for topic in {self._group_of[n] for n in names if n in self._group_of}:
            publisher, robots = self._groups[topic]
            msg = self._team_state(robots, [states[n] for n in robots], sim_time_ns)
            publish_counted(publisher, msg, self.published)
        if self._sensed and names:
            everyone = list(states)
            index = {name: k for k, name in enumerate(everyone)}
            # where each is: in the plane, or a flyer in 3-D
            dims = self.options.model.dims
            where = np.array([(states[n].x, states[n].y, states[n].z)[:dims] for n in everyone])
            for name in names:
                in_range = sensed_within(where, index[name], self.options.sensing_range)
                self._publish_sensed(name, states, [everyone[k] for k in in_range], sim_time_ns)

    def team(self, ticks: int, sim_time_ns: int, now: bool = False) -> None:
        """The whole team's state (``team_state_rate_hz``; with ``now``, whatever the rate),
        in the world frame, once per step at most."""
        every = self.options.team_every
        due = every and (now or ticks % every == 0)
        if not due or self._team_tick == ticks:
            return
        self._team_tick = ticks
        names, states = self.names, self.states(sim_time_ns)
        publish_counted(self._team, self._team_state(names, [states[n] for n in names], sim_time_ns), self.published)

    @staticmethod
    def _team_state(names: list[str], states: list[RobotState], sim_time_ns: int) -> TeamState:
        """Robots ``names`` at ``states``, in the world frame (each column an array of
        doubles, which the message takes and serializes as it is, not number by number)."""
        msg = TeamState(names=names)
        msg.header.stamp, msg.header.frame_id = stamp(sim_time_ns), WORLD_FRAME
        for field in ("x", "y", "yaw", "v", "vy", "w", "z", "vz"):
            setattr(msg, field, array("d", [getattr(s, field) for s in states]))
        return msg

    def _publish_odom(self, name: str, s: RobotState, sim_time_ns: int) -> None:
        """Odometry, the same transform on /tf, and the ground truth in the world frame.
        Serialized (:mod:`choirbot.ros.cdr`): every robot's, every step."""
        x, y, yaw = s.x, s.y, s.yaw
        if self.options.odom_from_start:
            x, y, yaw = odometry_from_start(self._start[name], (x, y, yaw))
        odom, truth = self._writers[name]
        _, _, qz, qw = yaw_quaternion(yaw)  # base_footprint: the heading, its twist's frame (a flyer's tilt left out)
        data = odom.pack(sim_time_ns, x, y, qz, qw, s.v, s.vy, s.w, s.z, s.vz)
        publish_counted(self._odom[name], data, self.published)
        if self._tf is not None:
            tf = TransformStamped(child_frame_id=self.frame(name, "base_footprint"))
            tf.header.stamp, tf.header.frame_id = stamp(sim_time_ns), self.frame(name, "odom")
            tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = x, y, s.z
            tf.transform.rotation.z, tf.transform.rotation.w = qz, qw
            publish_counted(self._tf, TFMessage(transforms=[tf]), self.published)
        if name in self._truth:
            _, _, qz, qw = yaw_quaternion(s.yaw)
            data = truth.pack(sim_time_ns, s.x, s.y, qz, qw, s.v, s.vy, s.w, s.z, s.vz)
            publish_counted(self._truth[name], data, self.published)

    def _publish_sensed(self, name: str, states: dict[str, RobotState], sensed: list[str], sim_time_ns: int) -> None:
        """What ``name``'s range sensor sees: each robot in range, pose and world velocity."""
        msg = SensedRobots(range=self.options.sensing_range, names=sensed)
        msg.header.stamp = stamp(sim_time_ns)
        msg.header.frame_id = "odom"
        for other in sensed:
            s = states[other]
            pose = Pose()
            pose.position.x, pose.position.y, pose.position.z = s.x, s.y, s.z
            q = pose.orientation
            q.x, q.y, q.z, q.w = yaw_quaternion(s.yaw)
            c, sn = math.cos(s.yaw), math.sin(s.yaw)
            msg.poses.append(pose)
            msg.velocities.append(Vector3(x=c * s.v - sn * s.vy, y=sn * s.v + c * s.vy, z=s.vz))
        publish_counted(self._sensed[name], msg, self.published)

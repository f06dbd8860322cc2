"""A group's robots' states, from the simulator in one message a step: the ``groups``
layout's batched odometry (choirbot_interfaces/TeamState on ``/group_<g>/state``).

The simulator sends a group its robots' states of the step together (an exposed
robot's odometry goes on its own topic too: :attr:`choirbot.runner.plan.Plan.exposed`),
and the group's node hands each agent's nodes their robot's, as the odometry would
have given it (:func:`odometry_values`: the same numbers, so the same trajectories),
instead of each node's subscription waking the process once per robot and step.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from choirbot_interfaces.msg import TeamState
from rclpy.node import Node
from rclpy.time import Time

from choirbot.core.unicycle import yaw_quaternion
from choirbot.ros.qos import PUBLISHER_DEPTH

#: ``(stamp_ns, values)``: a robot's state as :func:`choirbot.ros.cdr.read_odometry` reads its odometry.
StateReceiver = Callable[[int, np.ndarray], None]


def group_state_topic(group: int) -> str:
    """Where the simulator sends group ``group``'s robots' states."""
    return f"/group_{group}/state"


def odometry_values(x: float, y: float, yaw: float, v: float, vy: float, w: float, z: float,
                    vz: float) -> np.ndarray:  # fmt: skip
    """The 13 values of the odometry the simulator packs for such a state (the heading's
    quaternion, the twist in the body frame: :meth:`choirbot.ros.cdr.OdometryWriter.pack`)."""
    _, _, qz, qw = yaw_quaternion(yaw)
    return np.array([x, y, z, 0.0, 0.0, qz, qw, v, vy, vz, 0.0, 0.0, w])


class GroupStates:
    """Group ``group``'s robots' states (``robots``: by agent id, each agent's), each to
    the receivers of its robot."""

    def __init__(self, group: int, robots: Mapping[int, str]) -> None:
        self.topic = group_state_topic(group)
        self.robots = dict(robots)
        self._receivers: dict[str, list[StateReceiver]] = {}

    def attach(self, node: Node) -> None:
        node.create_subscription(TeamState, self.topic, self._on_state, PUBLISHER_DEPTH)

    def receive(self, odom_topic: str, receiver: StateReceiver) -> bool:
        """Hand ``receiver`` at every step the state of the robot whose odometry goes
        on ``odom_topic`` (``/<robot>/odom``); False for another topic (none of a robot's)."""
        parts = odom_topic.strip("/").split("/")
        if len(parts) != 2 or parts[1] != "odom":
            return False
        self._receivers.setdefault(parts[0], []).append(receiver)
        return True

    def gone(self, agent: int) -> None:
        """Agent ``agent`` has gone (a fault): its robot's state goes to nobody any more."""
        self._receivers.pop(self.robots.get(agent), None)

    def _on_state(self, msg: TeamState) -> None:
        stamp_ns = Time.from_msg(msg.header.stamp).nanoseconds
        columns = (msg.x, msg.y, msg.yaw, msg.v, msg.vy, msg.w, msg.z, msg.vz)
        for k, name in enumerate(msg.names):
            for receiver in self._receivers.get(name, ()):
                receiver(stamp_ns, odometry_values(*(float(c[k]) for c in columns)))

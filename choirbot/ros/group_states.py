"""A group's robots' states, from the simulator in one message a step: the ``groups``
layout's batched odometry (choirbot_interfaces/TeamState on ``/group_<g>/state``).

The simulator sends a group its robots' states of the step together (an exposed
robot's odometry goes on its own topic too: :attr:`choirbot.runner.plan.Plan.exposed`),
and the group's node hands each agent's nodes their robot's, as the odometry would
have given it (:func:`odometry_values`: the same numbers, so the same trajectories),
instead of each node's subscription waking the process once per robot and step.
"""

from __future__ import annotations

import time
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
        self._node: Node | None = None
        self._first: tuple[float, float] | None = None  # (wall, its executor's idle s) at the first state
        self._last: tuple[float, float] | None = None  # ... and at the last

    def attach(self, node: Node) -> None:
        self._node = node
        node.create_subscription(TeamState, self.topic, self._on_state, PUBLISHER_DEPTH)

    def busy(self) -> dict[str, float] | None:
        """From the first step's states to the last's: the wall seconds, and those the
        process was not waiting for work (its executor's
        :attr:`~choirbot.ros.executor.LeanExecutor.idle_s`); None before two steps, or
        under another executor."""
        if self._first is None or self._last is None or self._last[0] <= self._first[0]:
            return None
        wall = self._last[0] - self._first[0]
        return {"wall_s": round(wall, 3), "busy_s": round(wall - (self._last[1] - self._first[1]), 3)}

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
        idle = getattr(self._node.executor, "idle_s", None)
        if idle is not None:
            self._last = (time.monotonic(), idle)
            self._first = self._first or self._last
        stamp_ns = Time.from_msg(msg.header.stamp).nanoseconds
        rows = zip(msg.x, msg.y, msg.yaw, msg.v, msg.vy, msg.w, msg.z, msg.vz, strict=True)  # each robot's floats
        for name, row in zip(msg.names, rows, strict=True):
            for receiver in self._receivers.get(name, ()):
                receiver(stamp_ns, odometry_values(*row))  # each its own array

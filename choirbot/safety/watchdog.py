"""The robot's own guard: commands that stop coming stop the robot.

A real TurtleBot3 runs its last ``cmd_vel`` for as long as turtlebot3_node runs (the
board stops only when the node's heartbeat does), so an agent that crashes, or a
laptop whose Wi-Fi drops, leaves its robot driving. This node runs on the robot,
between the agent and the robot: the agent's last node publishes ``cmd_vel_agent``
(a remap, see :data:`~choirbot.core.robots.WATCHED_SUFFIX`), and the watchdog passes
each command on to ``cmd_vel`` as it comes, and commands zero once none has come for
``timeout_sec`` of wall time. A Crazyflie's (``cmd_full_state``) lands it instead, as
Crazyswarm2 lands one: ``notify_setpoints_stop`` (the setpoints give way to the
high-level commander), then ``land``, both remapped to the robot's
(:data:`~choirbot.core.robots.RobotModel.stop_services`).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from typing import Any

from builtin_interfaces.msg import Duration
from crazyflie_interfaces.msg import FullState
from crazyflie_interfaces.srv import Land, NotifySetpointsStop
from geometry_msgs.msg import Vector3
from rclpy.clock import Clock, ClockType

from choirbot.core.robots import WATCHDOG_TIMEOUT_S, WATCHED_SUFFIX
from choirbot.errors import ParameterError
from choirbot.ros.commands import declare_stamped, twist_message, twist_type, twist_values
from choirbot.ros.figures import WATCHDOG
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, declare_robot, require_positive
from choirbot.ros.qos import OVERRIDABLE, PUBLISHER_DEPTH, publish_counted
from choirbot.ros.spin import log_counts, log_published

#: How a watchdog lands a Crazyflie (Crazyswarm2's examples' values): motors off at
#: 4 cm, reached in 2.5 s.
LAND_HEIGHT_M, LAND_DURATION_SEC = 0.04, 2.5


class CommandWatchdog(LeanNode):
    """Subscribes ``<command>_agent``, publishes ``<command>`` (``cmd_vel``: Twist, or
    TwistStamped with ``enable_stamped_cmd_vel``; an integrator's ``velocity``).

    ROS parameters: ``robot`` (the model), ``enable_stamped_cmd_vel``, ``timeout_sec``
    (wall seconds, default :data:`WATCHDOG_TIMEOUT_S`), and for a flyer
    ``land_duration_sec`` (:data:`LAND_DURATION_SEC`). A command holding NaN or inf is
    dropped. A double integrator is refused: a zero acceleration does not stop it.
    """

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("watchdog", **node_kwargs)
        name = self.get_fully_qualified_name()
        self.model = declare_robot(self)
        if self.model.input == "acceleration":
            raise ParameterError(f"{name}: a {self.model.name} cannot be stopped by a zero command: no watchdog for it")
        self.timeout_sec: float = require_positive(
            self, "timeout_sec", declare(self, "timeout_sec", WATCHDOG_TIMEOUT_S, "no command this long: stop (wall s)")
        )
        self.stamped = declare_stamped(self) if self.model.unicycle else False
        kind = twist_type(self.stamped) if self.model.unicycle else FullState if self.model.flies else Vector3
        topic = self.model.command_topic
        if self.model.flies:
            self.land_duration = require_positive(self, "land_duration_sec", declare(
                self, "land_duration_sec", LAND_DURATION_SEC, "a landing's duration (s)"))  # fmt: skip
            self._notify = self.create_client(NotifySetpointsStop, "notify_setpoints_stop")
            self._land = self.create_client(Land, "land")
        self.publisher_ = self.create_publisher(kind, topic, PUBLISHER_DEPTH, qos_overriding_options=OVERRIDABLE)
        self.create_subscription(kind, topic + WATCHED_SUFFIX, self._on_command, 10)
        self.counts: Counter[str] = Counter()
        self.published: Counter[str] = Counter()
        self._last: float | None = None  # wall (monotonic) time of the latest command
        self._stopped = True  # the robot stands until the first command
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.timeout_sec / 5, self._check, clock=steady)
        self.get_logger().info(f"{topic}{WATCHED_SUFFIX} -> {topic}, zero after {self.timeout_sec:g} s of none")

    def _on_command(self, msg: Any) -> None:
        if self.model.unicycle:
            values = twist_values(msg)
        elif self.model.flies:
            p, v, a = msg.pose.position, msg.twist.linear, msg.acc
            values = (p.x, p.y, p.z, v.x, v.y, v.z, a.x, a.y, a.z)
        else:
            values = (msg.x, msg.y, msg.z)
        if not all(math.isfinite(v) for v in values):
            self.counts["rejected"] += 1
            self.get_logger().warning("dropped a command with NaN/inf", throttle_duration_sec=5.0)
            return
        self._last, self._stopped = time.monotonic(), False
        self.counts["forwarded"] += 1
        # the first command must reach the robot (in lockstep a simulator waits for it)
        publish_counted(self.publisher_, msg, self.published, first_readers=1, timeout_sec=1.0)

    def _check(self) -> None:
        if self._stopped or time.monotonic() - self._last <= self.timeout_sec:
            return
        self.counts["stops"] += 1
        self.get_logger().warning(f"no command for {self.timeout_sec:g} s: stopping the robot")
        self.stop_robot()

    def stop_robot(self) -> None:
        """Command zero, or land a flyer (also when this node's process is told to stop).
        A flyer's calls are not waited for: no callback of this node's executor blocks."""
        self._stopped = True
        if self.model.flies:
            self._notify.call_async(NotifySetpointsStop.Request())
            seconds = int(self.land_duration)
            duration = Duration(sec=seconds, nanosec=round((self.land_duration - seconds) * 1e9))
            self._land.call_async(Land.Request(height=LAND_HEIGHT_M, duration=duration))
            return
        if self.model.unicycle:
            msg = twist_message(0.0, 0.0, self.stamped, self.get_clock().now().nanoseconds)
        else:
            msg = Vector3()
        publish_counted(self.publisher_, msg, self.published)

    def report(self) -> None:
        if hasattr(self, "published"):
            log_counts(self, WATCHDOG, {self.get_namespace().strip("/"): dict(self.counts)})
            log_published(self, self.published)

"""The robot's own guard: commands that stop coming stop the robot.

A real TurtleBot3 runs its last ``cmd_vel`` for as long as turtlebot3_node runs (the
board stops only when the node's heartbeat does), so an agent that crashes, or a
laptop whose Wi-Fi drops, leaves its robot driving. This node runs on the robot,
between the agent and the robot: the agent's last node publishes ``cmd_vel_agent``
(a remap, see :data:`~choirbot.core.robots.WATCHED_SUFFIX`), and the watchdog passes
each command on to ``cmd_vel`` as it comes, and commands zero once none has come for
``timeout_sec`` of wall time.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from typing import Any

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


class CommandWatchdog(LeanNode):
    """Subscribes ``<command>_agent``, publishes ``<command>`` (``cmd_vel``: Twist, or
    TwistStamped with ``enable_stamped_cmd_vel``; an integrator's ``velocity``).

    ROS parameters: ``robot`` (the model), ``enable_stamped_cmd_vel``, ``timeout_sec``
    (wall seconds, default :data:`WATCHDOG_TIMEOUT_S`). A command holding NaN or inf is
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
        kind = twist_type(self.stamped) if self.model.unicycle else Vector3
        topic = self.model.command_topic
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
        values = twist_values(msg) if self.model.unicycle else (msg.x, msg.y, msg.z)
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
        """Command zero (also when this node's process is told to stop)."""
        self._stopped = True
        if self.model.unicycle:
            msg = twist_message(0.0, 0.0, self.stamped, self.get_clock().now().nanoseconds)
        else:
            msg = Vector3()
        publish_counted(self.publisher_, msg, self.published)

    def report(self) -> None:
        if hasattr(self, "published"):
            log_counts(self, WATCHDOG, {self.get_namespace().strip("/"): dict(self.counts)})
            log_published(self, self.published)

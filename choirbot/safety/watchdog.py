"""The robot's own guard: commands that stop coming stop the robot.

A real TurtleBot3 runs its last ``cmd_vel`` for as long as turtlebot3_node runs (the
board stops only when the node's heartbeat does), so an agent that crashes, or a
laptop whose Wi-Fi drops, leaves its robot driving. This node runs on the robot,
between the agent and the robot: the agent's last node publishes ``cmd_vel_agent``
(a remap, see :data:`~choirbot.core.robots.WATCHED_SUFFIX`), and the watchdog passes
each command on to ``cmd_vel`` as it comes, and commands zero once none has come for
``timeout_sec`` of wall time. The commands come signed under the team's key, and
only those that pass their check reach the robot (:mod:`choirbot.ros.signed`). A Crazyflie's (:class:`FlyerWatchdog`, on
``cmd_full_state``) lands it instead, as Crazyswarm2 lands one.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from typing import Any

from builtin_interfaces.msg import Duration
from crazyflie_interfaces.srv import Land, NotifySetpointsStop
from rclpy.clock import Clock, ClockType

from choirbot.core.robots import WATCHED_SUFFIX
from choirbot.errors import ParameterError
from choirbot.ros.commands import codec_for, declare_stamped
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare_positive, declare_robot
from choirbot.ros.qos import OVERRIDABLE, TEAM_QOS, publish_counted
from choirbot.ros.signed import CommandSubscription
from choirbot.ros.spin import log_counts, log_published
from choirbot.safety.figures import WATCHDOG

#: How a watchdog lands a Crazyflie (Crazyswarm2's examples' values): motors off at
#: 4 cm, reached in 2.5 s; and how long it waits for the answer before it asks again.
LAND_HEIGHT_M, LAND_DURATION_SEC, LAND_RETRY_SEC = 0.04, 2.5, 1.0


class CommandWatchdog(LeanNode):
    """Subscribes ``<command>_agent``, the agent's commands signed
    (:mod:`choirbot.ros.signed`: one that fails its check is dropped and counted, and
    keeps nothing going), publishes ``<command>`` (``cmd_vel``: Twist, or TwistStamped
    with ``enable_stamped_cmd_vel``; an integrator's ``velocity``).

    ROS parameters: ``robot`` (the model), ``enable_stamped_cmd_vel``, ``timeout_sec``
    (wall seconds, default the model's ``watchdog_timeout_s``). A command holding NaN or inf is
    dropped. A model without a watchdog (a double integrator: a zero acceleration does
    not stop it) is refused.
    """

    STOPS = "zero"  # what it does when commands stop, in its log

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("watchdog", **node_kwargs)
        name = self.get_fully_qualified_name()
        self.model = declare_robot(self)
        if self.model.watchdog is None:
            raise ParameterError(f"{name}: a {self.model.name} cannot be stopped by a zero command: no watchdog for it")
        self.timeout_sec: float = declare_positive(
            self, "timeout_sec", self.model.watchdog_timeout_s, "no command this long: stop (wall s)"
        )
        self.stamped = declare_stamped(self) if self.model.stampable else False
        topic = self.model.command_topic
        self.codec = codec_for(self.model, topic)
        # transient local: the first command reaches the robot however late it is matched
        kind = self.codec.kind(self.stamped)
        self.publisher_ = self.create_publisher(kind, topic, TEAM_QOS, qos_overriding_options=OVERRIDABLE)
        #: The agent's commands, signed: only those that pass reach the robot, and keep it going.
        self.input = CommandSubscription(self, self.codec.twin_of, topic + WATCHED_SUFFIX, self._on_command)
        self.counts: Counter[str] = Counter()
        self.published: Counter[str] = Counter()
        self._last: float | None = None  # wall (monotonic) time of the latest command
        self._stopped = True  # the robot stands until the first command
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.timeout_sec / 5, self._check, clock=steady)
        self.get_logger().info(f"{topic}{WATCHED_SUFFIX} -> {topic}, {self.STOPS} after {self.timeout_sec:g} s of none")

    def _on_command(self, data: bytes) -> None:
        msg = self.codec.standard(data, self.stamped)
        if not all(math.isfinite(v) for v in self.codec.values(msg)):
            self.counts["rejected"] += 1
            self.get_logger().warning("dropped a command with NaN/inf", throttle_duration_sec=5.0)
            return
        self._last, self._stopped = time.monotonic(), False
        self.counts["forwarded"] += 1
        publish_counted(self.publisher_, msg, self.published)

    def _check(self) -> None:
        if self._stopped or time.monotonic() - self._last <= self.timeout_sec:
            return
        self.counts["stops"] += 1
        self.get_logger().warning(f"no command for {self.timeout_sec:g} s: stopping the robot")
        self.stop_robot()

    def stop_robot(self) -> None:
        """Command zero (also when this node's process is told to stop)."""
        self._stopped = True
        publish_counted(self.publisher_, self.codec.zero(self.stamped, self.get_clock().now().nanoseconds),
                        self.published)  # fmt: skip

    def report(self) -> None:
        if hasattr(self, "published"):
            log_counts(self, WATCHDOG, {self.get_namespace().strip("/"): dict(self.counts)})
            log_published(self, self.published)
            self.input.report()


class FlyerWatchdog(CommandWatchdog):
    """A Crazyflie's watchdog: passes ``cmd_full_state_agent`` on to ``cmd_full_state``
    (``crazyflie_interfaces/msg/FullState``), and when none has come for ``timeout_sec``
    lands the flyer as Crazyswarm2 does: ``notify_setpoints_stop``, then ``land``
    (remapped to the robot's services by the runner). It asks again every
    :data:`LAND_RETRY_SEC` until the landing is answered, and forwards nothing more
    afterwards: setpoints to a landed Crazyflie would start its motors. ROS parameter
    ``land_duration_sec`` besides the others (:data:`LAND_DURATION_SEC`)."""

    STOPS = "land"

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(**node_kwargs)
        self.land_duration = declare_positive(self, "land_duration_sec", LAND_DURATION_SEC, "a landing's duration (s)")
        self._notify = self.create_client(NotifySetpointsStop, "notify_setpoints_stop")
        self._land = self.create_client(Land, "land")
        self._landing: tuple[float, Any] | None = None  # when the landing was asked for, and its answer

    def _on_command(self, data: bytes) -> None:
        if self._landing is not None:
            self.counts["after_landing"] += 1
            self.get_logger().warning("a setpoint after the flyer was landed: not passed on", throttle_duration_sec=5.0)
            return
        super()._on_command(data)

    def _check(self) -> None:
        if self._landing is not None:
            asked, answer = self._landing
            if not answer.done() and time.monotonic() - asked > LAND_RETRY_SEC:
                self._ask_to_land()  # lost, or nobody served it yet
            return
        super()._check()

    def stop_robot(self) -> None:
        """Land the flyer (also when this node's process is told to stop: then the
        request is sent, not waited for). No callback of this node's executor blocks."""
        self._stopped = True
        if self._landing is None:
            self._ask_to_land()

    def _ask_to_land(self) -> None:
        self._notify.call_async(NotifySetpointsStop.Request())
        seconds = int(self.land_duration)
        duration = Duration(sec=seconds, nanosec=round((self.land_duration - seconds) * 1e9))
        self._landing = (time.monotonic(), self._land.call_async(Land.Request(height=LAND_HEIGHT_M, duration=duration)))

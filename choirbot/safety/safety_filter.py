"""Safety level: one filter node per robot, between its law and its wheels."""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

import numpy as np
from choirbot_interfaces.msg import SensedRobots
from geometry_msgs.msg import TwistStamped, Vector3
from rclpy.parameter import Parameter
from rclpy.time import Time

from choirbot.core.robots import NOMINAL_SUFFIX
from choirbot.core.safety import (
    BRAKE,
    DEFAULT_DI_GAIN,
    DEFAULT_GAIN,
    PROJECTION_DISTANCE_M,
    DeadlockRule,
    Filtered,
    double_integrator_filter,
    keep_right,
    single_integrator_filter,
    unicycle_filter,
    unicycle_keep_right,
)
from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.errors import ParameterError
from choirbot.ros.cdr import read_twist, read_vector3
from choirbot.ros.commands import declare_stamped, twist_message, twist_type
from choirbot.ros.figures import SAFETY_FILTER
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, declare_robot, require_positive
from choirbot.ros.pose import Pose, subscribe_pose
from choirbot.ros.signed import CommandPublisher, CommandSubscription, declare_signed_output
from choirbot.ros.spin import log_counts, log_published

#: Braking gain (1/s) of a double integrator the filter stops.
STOP_BRAKE_GAIN = 2.0


class SafetyFilter(LeanNode):
    """Subscribes ``<command>_des`` (the law's command for this robot, signed:
    :mod:`choirbot.ros.signed`), ``odom`` and
    ``sensed_robots`` (choirbot_interfaces/SensedRobots); publishes ``<command>``, the
    nearest command that keeps the robot ``safety_distance_m`` from every sensed robot
    (:mod:`choirbot.core.safety`, by the robot model: ``cmd_vel`` for a TurtleBot3,
    ``velocity`` or ``acceleration`` for an integrator; for a flyer, in 3-D, its law's
    ``input_topic``, ``velocity`` or ``acceleration``, which its controller then
    takes). A robot deadlocked by others follows the keep-right rule
    (:class:`~choirbot.core.safety.DeadlockRule`).

    ROS parameters: ``agent_id``, ``robot`` (the model), ``input_topic`` (a flyer's),
    ``signed_output`` (the command goes to the agent's controller or watchdog), ``enable_stamped_cmd_vel`` (a
    TurtleBot3's commands are TwistStamped: :mod:`choirbot.ros.commands`), ``safety_distance_m``,
    ``gain`` (the barrier's; the model's default when 0), ``limit`` (an integrator's
    largest velocity or acceleration; 0: the model's), ``projection_distance_m`` (a
    unicycle's), ``deadlock_detect_s`` (sim s), ``lockstep`` (each command is filtered
    with the odometry and sensed robots of its own step, waiting for them if need be;
    otherwise the latest, stopping the robot when they are older than
    ``stale_after_sec`` wall seconds).
    """

    def __init__(self, pos_handler: str | None = "pubsub", pos_topic: str | None = None, **node_kwargs: Any) -> None:
        super().__init__("safety", **node_kwargs)
        self.agent_id: int = declare(self, "agent_id", Parameter.Type.INTEGER, "id of this agent", read_only=True)
        self.model = declare_robot(self)
        self.distance: float = require_positive(
            self, "safety_distance_m", declare(self, "safety_distance_m", 0.3, "centre-to-centre distance kept (m)")
        )
        self.dims = self.model.dims
        topic = self.model.command_topic
        if self.model.flies:  # between the law and the controller
            topic = declare(self, "input_topic", self.model.input, f"the law's input: one of {list(self.model.inputs)}")
            if topic not in self.model.inputs:
                raise ParameterError(f"{self.get_fully_qualified_name()}: parameter 'input_topic' must be one of "
                                     f"{list(self.model.inputs)}, got {topic!r}")  # fmt: skip
        order2 = topic == "acceleration"
        self.order2 = order2
        gain = declare(self, "gain", 0.0, "barrier gain (0: the model's default)")
        self.gain = gain if gain > 0 else (DEFAULT_DI_GAIN if order2 else DEFAULT_GAIN)
        limit = declare(self, "limit", 0.0, "largest velocity or acceleration of an integrator (0: the model's)")
        self.limit = limit if limit > 0 else (self.model.max_acceleration if order2 else self.model.max_speed)
        self.projection = require_positive(
            self,
            "projection_distance_m",
            declare(self, "projection_distance_m", PROJECTION_DISTANCE_M, "a unicycle's point ahead of the axle (m)"),
        )
        self._limits = self.model.wheels  # a unicycle's (integrators have none)
        self.rule = DeadlockRule(
            detect_s=require_positive(
                self, "deadlock_detect_s", declare(self, "deadlock_detect_s", 0.5, "blocked this long: deadlock (s)")
            )
        )
        self.lockstep: bool = declare(self, "lockstep", False, "filter each command with its own step's data")
        self.stale_after = require_positive(
            self, "stale_after_sec", declare(self, "stale_after_sec", 1.0, "older sensing stops the robot (wall s)")
        )
        self.current_pose = Pose()
        self.sensed: SensedRobots | None = None
        self._received_at = {"pose": -np.inf, "sensed": -np.inf}  # wall (monotonic) time of the latest
        self._used_stamp: int | None = None
        self._pending: tuple[float, float] | None = None
        self._previous_stamp: int | None = None
        self.counts: Counter[str] = Counter()
        self.active_s = self.max_change = self.total_change = 0.0
        self.published: Counter[str] = Counter()
        signed = declare_signed_output(self)
        self.stamped = (declare_stamped(self) or signed) if self.model.unicycle else False
        kind = twist_type(self.stamped) if self.model.unicycle else Vector3
        self.output = CommandPublisher(self, kind, topic, signed)
        #: The law's command, signed (a twist's: a TwistStamped's twin).
        self.input = CommandSubscription(self, TwistStamped if self.model.unicycle else Vector3,
                                         topic + NOMINAL_SUFFIX, self._on_command)  # fmt: skip
        self.create_subscription(SensedRobots, "sensed_robots", self._on_sensed, 10)
        self.subscription = subscribe_pose(
            self, self.current_pose, pos_handler or "odom", pos_topic, callback=self._on_pose
        )
        self.get_logger().info(
            f"safety filter {self.agent_id}: {topic}{NOMINAL_SUFFIX} -> {topic}, keeping {self.distance:g} m"
            + (" (lockstep)" if self.lockstep else "")
        )

    def stop_robot(self) -> None:
        """On timers, the process is going down: stop the robot once (see
        :meth:`choirbot.controller.UnicycleVelocityController.stop_robot`)."""
        if not self.lockstep:
            self._send(self._stop())

    def _on_command(self, data: bytes) -> None:
        nominal = read_twist(data, stamped=True) if self.model.unicycle else read_vector3(data)[: self.dims]
        self._pending = nominal
        self._try()

    def _on_pose(self) -> None:
        self._received_at["pose"] = time.monotonic()
        self._try()

    def _on_sensed(self, msg: SensedRobots) -> None:
        if not len(msg.names) == len(msg.poses) == len(msg.velocities):
            self.counts["rejected"] += 1
            self.get_logger().warning(
                f"dropped sensed_robots with {len(msg.names)} names, {len(msg.poses)} poses and "
                f"{len(msg.velocities)} velocities: one of each per robot ({self.counts['rejected']} so far)",
                throttle_duration_sec=5.0,
            )
            return
        self.sensed = msg
        self._received_at["sensed"] = time.monotonic()
        self._try()

    def _stamp(self, msg: SensedRobots | None) -> int | None:
        return None if msg is None else Time.from_msg(msg.header.stamp).nanoseconds

    def _try(self) -> None:
        """Filter the pending command once its data are in (lockstep: its own step's)."""
        if self._pending is None:
            return
        stamp = self.current_pose.stamp_ns
        if self.lockstep:
            if stamp is None or stamp == self._used_stamp or self._stamp(self.sensed) != stamp:
                return  # this step's odometry or sensed robots are still on the way
        elif time.monotonic() - min(self._received_at.values()) > self.stale_after:
            self._pending = None
            self.counts["stale"] += 1
            self.get_logger().warning(
                f"no odometry or sensed robots for {self.stale_after:g} s: stopping the robot",
                throttle_duration_sec=5.0,
            )
            self._send(self._stop())
            return
        nominal, self._pending = self._pending, None
        self._used_stamp = stamp
        self._send(self._filter(np.array(nominal, dtype=float), stamp))

    def _others(self) -> tuple[np.ndarray, np.ndarray]:
        """The sensed robots' poses (K, 4) as x, y, yaw, z, and velocities (K, dims)."""
        msg = self.sensed
        poses = np.array(
            [(p.position.x, p.position.y,
              yaw_from_quaternion(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w), p.position.z)
             for p in msg.poses]
        ).reshape(-1, 4)  # fmt: skip
        velocities = np.array([(v.x, v.y, v.z)[: self.dims] for v in msg.velocities]).reshape(-1, self.dims)
        return poses, velocities

    def _filter(self, nominal: np.ndarray, stamp: int) -> np.ndarray:
        """The filtered command, the deadlock rule applied, and what it did counted."""
        dt = 0.0 if self._previous_stamp is None else (stamp - self._previous_stamp) * 1e-9
        self._previous_stamp = stamp
        result = self._solve(nominal)
        before, after = self._speed(nominal), self._speed(result.u)
        if self.rule.update(dt, before, after, result.changed):
            if self.rule.episodes > self.counts["deadlocks"]:
                self.counts["deadlocks"] = self.rule.episodes
                self.get_logger().warning(
                    f"deadlock at t = {stamp * 1e-9:.2f} s: held by {list(self.sensed.names)}; keeping right"
                )
            result = self._solve(self._keep_right(nominal))
        self.counts["commands"] += 1
        if result.changed:
            self.counts["changed"] += 1
            self.counts["braked"] += result.status == BRAKE
            self.active_s += dt
            change = self._speed(result.u - nominal)
            self.max_change, self.total_change = max(self.max_change, change), self.total_change + change
        return result.u

    def _solve(self, nominal: np.ndarray) -> Filtered:
        poses, velocities = self._others()
        pose = self.current_pose
        if self.model.unicycle:
            state = np.array([pose.position[0], pose.position[1], pose.yaw])
            return unicycle_filter(*nominal, state, poses[:, :3], safety_distance=self.distance, limits=self._limits,
                                   gain=self.gain, projection_distance=self.projection)  # fmt: skip
        where = poses[:, [0, 1, 3]] if self.dims == 3 else poses[:, :2]
        if self.order2:
            return double_integrator_filter(
                nominal, pose.position, pose.world_velocity, where, velocities,
                safety_distance=self.distance, gain=self.gain, limit=self.limit, dims=self.dims,
            )  # fmt: skip
        return single_integrator_filter(nominal, pose.position, where, safety_distance=self.distance, gain=self.gain,
                                        limit=self.limit, dims=self.dims)  # fmt: skip

    def _keep_right(self, nominal: np.ndarray) -> np.ndarray:
        if self.model.unicycle:
            return np.array(unicycle_keep_right(*nominal, self.current_pose.yaw, self.projection))
        return keep_right(nominal)

    def _speed(self, command: np.ndarray) -> float:
        """How fast a command moves the robot's filtered point (a unicycle's projection point)."""
        if self.model.unicycle:
            return float(np.hypot(command[0], self.projection * command[1]))
        return float(np.linalg.norm(command))

    def _stop(self) -> np.ndarray:
        """What stops the robot: zero, or a double integrator's brake."""
        if self.order2 and self.current_pose.velocity is not None:
            return -STOP_BRAKE_GAIN * self.current_pose.world_velocity[: self.dims]
        return np.zeros(2 if self.model.unicycle else self.dims)

    def _send(self, command: np.ndarray) -> None:
        if self.model.unicycle:
            msg = twist_message(command[0], command[1], self.stamped, self.current_pose.stamp_ns)
        else:
            msg = Vector3(x=float(command[0]), y=float(command[1]), z=float(command[2]) if self.dims == 3 else 0.0)
        self.output.publish(msg, self.published)

    def summary(self) -> dict:
        """What the filter did: commands filtered, changed, braked, deadlocks, stale
        (timer mode), sensed messages rejected, the sim seconds it was changing the
        commands, and by how much (the filtered point's m/s)."""
        changed = self.counts["changed"]
        return {
            **{k: self.counts[k] for k in ("commands", "changed", "braked", "deadlocks", "stale", "rejected")},
            "active_s": round(self.active_s, 3),
            "max_change": round(self.max_change, 4),
            "mean_change": round(self.total_change / changed, 4) if changed else 0.0,
        }

    def report(self) -> None:
        if hasattr(self, "published"):
            log_counts(self, SAFETY_FILTER, {self.get_namespace().strip("/"): self.summary()})
            log_published(self, self.published)
            self.input.report()

"""Safety level: one filter node per robot, between its law and its wheels."""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

import numpy as np
from choirbot_interfaces.msg import SensedRobots
from rclpy.parameter import Parameter
from rclpy.time import Time

from choirbot.core.references import resolved
from choirbot.core.robots import NOMINAL_SUFFIX
from choirbot.core.safety import BRAKE, PROJECTION_DISTANCE_M, DeadlockRule, Filtered
from choirbot.core.unicycle import yaw_from_quaternion
from choirbot.errors import ParameterError
from choirbot.ros.commands import codec_for, declare_stamped
from choirbot.ros.group_states import GroupStates
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, declare_positive, declare_robot
from choirbot.ros.pose import Pose, subscribe_pose
from choirbot.ros.signed import CommandPublisher, CommandSubscription, declare_signed_output
from choirbot.ros.spin import log_counts, log_published
from choirbot.safety.figures import SAFETY_FILTER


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
    ``stale_after_sec`` wall seconds). With ``states`` (a batched group's:
    :mod:`choirbot.ros.group_states`) its pose comes with its group's robots' states.
    """

    def __init__(self, pos_handler: str | None = "pubsub", pos_topic: str | None = None, *,
                 states: GroupStates | None = None, **node_kwargs: Any) -> None:  # fmt: skip
        super().__init__("safety", **node_kwargs)
        self.agent_id: int = declare(self, "agent_id", Parameter.Type.INTEGER, "id of this agent", read_only=True)
        self.model = declare_robot(self)
        self.distance: float = declare_positive(self, "safety_distance_m", 0.3, "centre-to-centre distance kept (m)")
        self.dims = self.model.dims
        law_input = declare(self, "input_topic", self.model.input, f"the law's input: one of {list(self.model.inputs)}")
        if law_input not in self.model.inputs:
            raise ParameterError(f"{self.get_fully_qualified_name()}: parameter 'input_topic' must be one of "
                                 f"{list(self.model.inputs)}, got {law_input!r}")  # fmt: skip
        topic = self.model.filtered_topic(law_input)  # the robot's command, or a flyer's law's input
        gain = declare(self, "gain", 0.0, "barrier gain (0: the model's default)")
        limit = declare(self, "limit", 0.0, "largest velocity or acceleration of an integrator (0: the model's)")
        projection = declare_positive(
            self, "projection_distance_m", PROJECTION_DISTANCE_M, "a unicycle's point ahead of the axle (m)"
        )
        #: What is kept safe, as the model says (:mod:`choirbot.core.safety_maps`).
        self.map = resolved(self.model.safety)(self.model, 2 if topic == "acceleration" else 1, self.distance, gain,
                                               limit, projection)  # fmt: skip
        self.rule = DeadlockRule(
            detect_s=declare_positive(self, "deadlock_detect_s", 0.5, "blocked this long: deadlock (s)")
        )
        self.lockstep: bool = declare(self, "lockstep", False, "filter each command with its own step's data")
        self.stale_after = declare_positive(self, "stale_after_sec", 1.0, "older sensing stops the robot (wall s)")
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
        self.codec = codec_for(self.model, topic)
        self.stamped = (declare_stamped(self) or signed) if self.model.stampable else False  # a twin is stamped
        self.output = CommandPublisher(self, self.codec.kind(self.stamped), topic, signed)
        #: The law's command, signed.
        self.input = CommandSubscription(self, self.codec.twin_of, topic + NOMINAL_SUFFIX, self._on_command)
        self.create_subscription(SensedRobots, "sensed_robots", self._on_sensed, 10)
        self.subscription = subscribe_pose(
            self, self.current_pose, pos_handler or "odom", pos_topic, callback=self._on_pose, states=states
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
        self._pending = self.codec.read(data, True)  # a twin reads as its standard message, stamped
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
        before, after = self.map.reachable_speed(nominal), self._speed(result.u)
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

    def _velocity(self) -> np.ndarray | None:
        pose = self.current_pose
        return None if pose.velocity is None else pose.world_velocity

    def _solve(self, nominal: np.ndarray) -> Filtered:
        pose = self.current_pose
        return self.map.solve(nominal, pose.position, pose.yaw, self._velocity(), *self._others())

    def _keep_right(self, nominal: np.ndarray) -> np.ndarray:
        return self.map.keep_right(nominal, self.current_pose.yaw)

    def _speed(self, command: np.ndarray) -> float:
        """How fast a command moves the robot's filtered point (a unicycle's projection point)."""
        return self.map.speed(command)

    def _stop(self) -> np.ndarray:
        """What stops the robot: zero, or a double integrator's brake."""
        return self.map.stop(self._velocity())

    def _send(self, command: np.ndarray) -> None:
        self.output.publish(self.codec.pack(command, self.stamped, self.current_pose.stamp_ns), self.published)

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

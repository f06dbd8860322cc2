"""Controller level: turn the guidance's input into commands for the robot."""

from __future__ import annotations

from collections import Counter
from typing import Any, ClassVar

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.parameter import Parameter

from choirbot.core.parameters import LawParameter
from choirbot.core.unicycle import BURGER, UnicycleLimits, create_si_to_uni_map
from choirbot.errors import ParameterError
from choirbot.ros.cdr import read_vector3
from choirbot.ros.commands import STAMPED_PARAMETER, declare_stamped, twist_message, twist_type
from choirbot.ros.group_states import GroupStates
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, declare_law_parameters, declare_positive
from choirbot.ros.pose import POSE_PARAMETERS, POSE_TIMEOUT_SEC, Pose, subscribe_pose
from choirbot.ros.signed import SIGNED_PARAMETER, CommandPublisher, CommandSubscription, declare_signed_output
from choirbot.ros.spin import log_published

#: Below this speed (m/s) a velocity stops a unicycle: the TurtleBot3's own resolution
#: is 0.01 m/s, and the map's linear gain halves the speed.
DEADBAND_M_S = 0.005


class Controller(LeanNode):
    """Base ROS node of the controller level.

    ROS parameter ``agent_id`` (int), and the class's
    :class:`~choirbot.core.parameters.LawParameter` attributes (which a scenario sets
    under ``controller: {parameters: ...}``). Attribute ``current_pose`` is kept up to
    date from ``pos_handler``/``pos_topic`` as in :class:`~choirbot.guidance.Guidance`
    (with ``states``, a batched group's: from its robots' states);
    :meth:`on_pose` is called after each update.
    """

    ros_parameters = ("agent_id", *POSE_PARAMETERS)

    def __init__(self, pos_handler: str | None = None, pos_topic: str | None = None, *,
                 states: GroupStates | None = None, **node_kwargs: Any) -> None:  # fmt: skip
        super().__init__("controller", **node_kwargs)
        self.agent_id: int = declare(self, "agent_id", Parameter.Type.INTEGER, "id of this agent", read_only=True)
        self.current_pose = Pose()
        if pos_handler is not None:
            self.subscription = subscribe_pose(self, self.current_pose, pos_handler, pos_topic, callback=self.on_pose,
                                               states=states)  # fmt: skip
        declare_law_parameters(self)  # last: the node's own names are taken by now

    def on_pose(self) -> None:
        """Called after each new pose (nothing by default)."""


class PairedVelocityController(Controller):
    """What a controller that takes the guidance's ``velocity`` (geometry_msgs/Vector3,
    world frame, signed: :mod:`choirbot.ros.signed`) shares: each velocity paired with the odometry it is for, and the
    robot stopped when the pose goes stale. A subclass turns a velocity into its robot's
    command (:meth:`command`) and says how that robot stops (:meth:`stop`).

    ROS parameter ``lockstep`` (default false): each velocity is turned into a command
    with the first odometry newer than the one the previous command used, waiting for
    it if need be, so that step k's command uses step k's pose (the guidance's
    velocity for step k can overtake step k's odometry on its way here). Otherwise the
    latest odometry is used, and a velocity that comes when the pose source has been
    quiet for ``pose_timeout_sec`` (wall seconds) stops the robot; so does the process
    going down (:meth:`stop_robot`).
    """

    #: What it may take from the guidance (ROS parameter ``input_topic``: the first by default).
    inputs: ClassVar[tuple[str, ...]] = ("velocity",)
    ros_parameters = ("input_topic", "lockstep", "pose_timeout_sec", SIGNED_PARAMETER)

    def __init__(self, pos_handler: str | None = None, pos_topic: str | None = None, **node_kwargs: Any) -> None:
        super().__init__(pos_handler, pos_topic, **node_kwargs)
        self.input_topic: str = declare(self, "input_topic", self.inputs[0], f"the guidance's input: {self.inputs}")
        if self.input_topic not in self.inputs:
            raise ParameterError(f"{self.get_fully_qualified_name()}: parameter 'input_topic' must be one of "
                                 f"{list(self.inputs)}, got {self.input_topic!r}")  # fmt: skip
        self.rejected_velocities = 0
        self.lockstep: bool = declare(self, "lockstep", False, "pair each velocity with the next odometry")
        self.pose_timeout_sec: float = declare_positive(
            self, "pose_timeout_sec", POSE_TIMEOUT_SEC, "older pose: stop (timers; wall s)"
        )
        self._used_stamp: int | None = None  # stamp of the odometry the last command used
        self._pending: np.ndarray | None = None  # a velocity waiting for its odometry (lockstep)
        self.published: Counter[str] = Counter()
        #: The guidance's velocity, signed (:mod:`choirbot.ros.signed`).
        self.input = CommandSubscription(self, Vector3, self.input_topic, self.control_callback)
        #: Where the commands go: the robot, or (``signed_output``) the agent's safety filter or watchdog.
        self.signed_output = declare_signed_output(self)

    def command(self, u: np.ndarray) -> None:
        """Command the robot with the guidance's world-frame input ``u`` (3,), from
        ``self.current_pose``."""
        raise NotImplementedError

    def stop(self) -> None:
        """Command the robot to stop."""
        raise NotImplementedError

    def control_callback(self, data: bytes) -> None:
        """A velocity, serialized and checked (:mod:`choirbot.ros.signed`: one per step)."""
        u = np.array(read_vector3(data))
        if not np.isfinite(u).all():
            self.rejected_velocities += 1
            self.get_logger().warning(
                f"dropped a velocity with NaN/inf ({self.rejected_velocities} so far)", throttle_duration_sec=5.0
            )
            return
        if self.lockstep and (self.current_pose.stamp_ns is None or self.current_pose.stamp_ns == self._used_stamp):
            self._pending = u  # its odometry is still on the way
            return
        self._command(u)

    def on_pose(self) -> None:
        if self._pending is not None:
            u, self._pending = self._pending, None
            self._command(u)

    def _command(self, u: np.ndarray) -> None:
        if self.current_pose.orientation is None:
            return
        if not self.lockstep and self.current_pose.age() > self.pose_timeout_sec:
            self.get_logger().warning(
                f"no pose for {self.pose_timeout_sec:g} s: stopping the robot", throttle_duration_sec=5.0
            )
            self.stop()
            return
        self._used_stamp = self.current_pose.stamp_ns
        self.command(u)

    def report(self) -> None:
        if hasattr(self, "published"):
            log_published(self, self.published)
            self.input.report()


class UnicycleVelocityController(PairedVelocityController):
    """Subscribes ``velocity`` (geometry_msgs/Vector3, world frame, signed), publishes ``cmd_vel``
    (geometry_msgs/Twist, or with ROS parameter ``enable_stamped_cmd_vel`` TwistStamped,
    stamped with the odometry it was computed from: :mod:`choirbot.ros.commands`; with
    ``signed_output``, to the agent's safety filter or watchdog, a TwistStamped's signed twin), each
    velocity paired with its odometry (:class:`PairedVelocityController`).

    The map is :func:`choirbot.core.unicycle.create_si_to_uni_map` with the ROS parameters
    ``linear_gain`` (k, default 0.5) and ``angular_gain`` (s, rad/s, default pi/8),
    clamped to ``max_linear_speed`` (m/s) and ``max_angular_speed`` (rad/s), which
    default to the TurtleBot3 Burger's 0.22 and 2.84; a velocity of at most ``deadband``
    (m/s, default 0.005) stops the robot rather than turn it in place.
    """

    linear_gain = LawParameter(0.5, "k: v = k * (velocity along the heading)", positive=True)
    angular_gain = LawParameter(np.pi / 8, "s (rad/s): w = s * heading error / (pi/2)", positive=True)
    max_linear_speed = LawParameter(BURGER.max_linear, "linear speed limit (m/s)", positive=True)
    max_angular_speed = LawParameter(BURGER.max_angular, "angular speed limit (rad/s)", positive=True)
    deadband = LawParameter(DEADBAND_M_S, "velocities up to this stop the robot (m/s)")
    ros_parameters = (STAMPED_PARAMETER,)

    def __init__(self, pos_handler: str | None = None, pos_topic: str | None = None, **node_kwargs: Any) -> None:
        super().__init__(pos_handler, pos_topic, **node_kwargs)
        limits = UnicycleLimits(
            self.max_linear_speed, self.max_angular_speed, BURGER.wheel_radius, BURGER.wheel_separation
        )
        self._si_to_uni = create_si_to_uni_map(
            linear_gain=self.linear_gain, angular_gain=self.angular_gain, limits=limits, deadband=self.deadband
        )
        self.stamped = declare_stamped(self) or self.signed_output  # a signed twist is a TwistStamped's twin
        self.output = CommandPublisher(self, twist_type(self.stamped), "cmd_vel", self.signed_output)

    def command(self, u: np.ndarray) -> None:
        self.send_input(*self._si_to_uni.one(float(u[0]), float(u[1]), self.current_pose.yaw))

    def stop(self) -> None:
        self.send_input(0.0, 0.0)

    def send_input(self, v: float, w: float) -> None:
        msg = twist_message(v, w, self.stamped, self._used_stamp)
        self.output.publish(msg, self.published)

    def stop_robot(self) -> None:
        """On timers, the process is going down: command zero once (a real TurtleBot3
        keeps its last command). In lockstep the simulator stops the robot itself."""
        if not self.lockstep:
            self.stop()

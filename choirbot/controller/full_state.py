"""A quadrotor's controller on the agent's side: the guidance's velocity or acceleration
as the full-state setpoints a Crazyflie takes (Crazyswarm2's ``cmd_full_state``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from crazyflie_interfaces.msg import FullState

from choirbot.controller.controller import PairedVelocityController
from choirbot.core.parameters import LawParameter
from choirbot.ros.signed import CommandPublisher

#: How far (m) the robot may be from the double integrator an acceleration drives before
#: it starts again where the robot is; and, for a double integrator at rest told to stay
#: so (a leader), before it starts again there (so that it holds where it came to once
#: its takeoff is over, not where it was a moment before).
RESYNC_M, STILL_RESYNC_M = 0.05, 0.01


class FullStateController(PairedVelocityController):
    """Subscribes the guidance's input (signed geometry_msgs/Vector3, world frame, 3-D) on its
    ROS parameter ``input_topic``, ``velocity`` (the default) or ``acceleration``, and
    publishes ``cmd_full_state`` (crazyflie_interfaces/FullState, or its signed twin
    to the flyer's watchdog with ``signed_output``: :mod:`choirbot.ros.signed`), stamped with the pose
    it was made from. For a velocity: the position the robot's pose had, and the
    velocity to fly at from there (no acceleration). For an acceleration: the state of a
    double integrator driven by the accelerations (so that the robot flies as ChoiRbot's
    double integrators do, its own velocity damped by the tracking), started at rest
    where the robot is, and again whenever the robot is more than :data:`RESYNC_M` from
    it (as while it takes off; :data:`RESYNC_M`, and for a robot told to stand still
    :data:`STILL_RESYNC_M`: the leaders of a bearing formation, whose acceleration is
    zero, then hold where their takeoff ended). The robot's on-board controller tracks it
    (:mod:`sim_bridge.quadrotor_world`: the setpoint moves on with its velocity and
    acceleration between two). Stopping is a setpoint where the robot is, at rest: it
    hovers there. Each input is paired with its odometry
    (:class:`~choirbot.controller.controller.PairedVelocityController`)."""

    inputs = ("velocity", "acceleration")

    max_speed = LawParameter(1.0, "the double integrator's top speed, the robot's (m/s)", positive=True)

    def __init__(self, pos_handler: str | None = None, pos_topic: str | None = None, **node_kwargs: Any) -> None:
        super().__init__(pos_handler, pos_topic, **node_kwargs)
        #: The double integrator's state (position, velocity) and its pose's stamp (acceleration input).
        self._reference: tuple[np.ndarray, np.ndarray, int] | None = None
        self._last_u = np.zeros(3)  # the acceleration it moves with
        self.output = CommandPublisher(self, FullState, "cmd_full_state", self.signed_output)

    def command(self, u: np.ndarray) -> None:
        pose = self.current_pose
        if self.input_topic == "velocity":
            self.send_setpoint(pose.position, u, np.zeros(3))
            return
        stamp, ref = pose.stamp_ns, self._reference
        if ref is not None:  # the last setpoint, moved on to this pose's time as the robot's controller moves it
            dt = max(stamp - ref[2], 0) * 1e-9
            p, v = ref[0] + dt * ref[1] + dt**2 / 2 * self._last_u, ref[1] + dt * self._last_u
            speed = float(np.linalg.norm(v))
            if speed > self.max_speed:  # as the robot clamps it
                v *= self.max_speed / speed
            still = not np.any(ref[1]) and not np.any(u) and not np.any(self._last_u)
            if float(np.linalg.norm(p - pose.position)) > (STILL_RESYNC_M if still else RESYNC_M):
                ref = None
        if ref is None:
            p, v = pose.position.copy(), np.zeros(3)  # at rest: a velocity it had then would last
        self._reference, self._last_u = (p, v, stamp), u
        self.send_setpoint(p, v, u)

    def stop(self) -> None:
        self._reference = None
        self.send_setpoint(self.current_pose.position, np.zeros(3), np.zeros(3))

    def send_setpoint(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> None:
        msg = FullState()
        if self._used_stamp is not None:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self._used_stamp, 10**9)
        msg.header.frame_id = "world"
        p, v, a = msg.pose.position, msg.twist.linear, msg.acc
        p.x, p.y, p.z = (float(c) for c in position)
        v.x, v.y, v.z = (float(c) for c in velocity)
        a.x, a.y, a.z = (float(c) for c in acceleration)
        msg.pose.orientation.w = 1.0  # heading 0, as the controller keeps it
        self.output.publish(msg, self.published)

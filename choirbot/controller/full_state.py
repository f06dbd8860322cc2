"""A quadrotor's controller on the agent's side: the guidance's velocity as the
full-state setpoints a Crazyflie takes (Crazyswarm2's ``cmd_full_state``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from crazyflie_interfaces.msg import FullState

from choirbot.controller.controller import PairedVelocityController
from choirbot.ros.qos import OVERRIDABLE, PUBLISHER_DEPTH, publish_counted


class FullStateController(PairedVelocityController):
    """Subscribes ``velocity`` (geometry_msgs/Vector3, world frame, 3-D), publishes
    ``cmd_full_state`` (crazyflie_interfaces/FullState): the position the robot's pose
    had, the velocity to fly at from there, no acceleration; stamped with that pose.
    The robot's on-board controller tracks it (:mod:`sim_bridge.quadrotor_world`: the
    setpoint moves on at its velocity between two). Stopping is a setpoint where the
    robot is, at rest: it hovers there. Each velocity is paired with its odometry
    (:class:`~choirbot.controller.controller.PairedVelocityController`)."""

    def __init__(self, pos_handler: str | None = None, pos_topic: str | None = None, **node_kwargs: Any) -> None:
        super().__init__(pos_handler, pos_topic, **node_kwargs)
        self.publisher_ = self.create_publisher(FullState, "cmd_full_state", PUBLISHER_DEPTH,
                                                qos_overriding_options=OVERRIDABLE)  # fmt: skip

    def command(self, u: np.ndarray) -> None:
        self.send_setpoint(self.current_pose.position, u)

    def stop(self) -> None:
        self.send_setpoint(self.current_pose.position, np.zeros(3))

    def send_setpoint(self, position: np.ndarray, velocity: np.ndarray) -> None:
        msg = FullState()
        if self._used_stamp is not None:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self._used_stamp, 10**9)
        msg.header.frame_id = "world"
        p, v = msg.pose.position, msg.twist.linear
        p.x, p.y, p.z = (float(c) for c in position)
        v.x, v.y, v.z = (float(c) for c in velocity)
        msg.pose.orientation.w = 1.0  # heading 0, as the controller keeps it
        # In lockstep the simulator waits for this robot's first command: it must arrive.
        publish_counted(self.publisher_, msg, self.published, first_readers=int(self.lockstep), timeout_sec=1.0)

"""A motion-capture system standing in for a lab's: each robot's pose as vrpn_mocap
publishes it (geometry_msgs/PoseStamped on ``/vrpn_mocap/<ns>/pose``, frame ``world``,
best-effort QoS), sampled from the simulator's ground truth with the flaws a real one
has: latency, noise and dropped samples.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.qos import qos_profile_sensor_data

from choirbot.core.frames import MOCAP_TOPIC, euler_quaternion
from choirbot.errors import ParameterError
from choirbot.ros.params import declare, require_non_negative
from choirbot.ros.qos import publish_counted

#: The frame motion capture reports in (vrpn_mocap's default).
WORLD_FRAME = "world"


class MocapStandIn:
    """Part of the simulator node ``sim``, from its ROS parameters: ``mocap_rate_hz``
    (samples per sim second; the clock rate a whole multiple of it), ``mocap_latency_sec``
    (sim seconds from capture to publication; the stamp is the capture's),
    ``mocap_noise_m`` and ``mocap_noise_rad`` (standard deviations of the noise of
    each coordinate, and of the yaw), ``mocap_dropout`` (chance a sample of a robot is lost) and ``mocap_seed``."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim
        where = f"{sim.get_fully_qualified_name()}: parameter"
        rate = sim.get_parameter("mocap_rate_hz").value
        every = 1e9 / rate / sim.options.tick_ns
        if not (math.isfinite(every) and every >= 1 - 1e-9 and abs(every - round(every)) < 1e-9):
            raise ParameterError(f"{where} 'mocap_rate_hz' ({rate:g}) must divide the clock rate")
        self.every = round(every)
        latency, self.noise_m, self.noise_rad = (
            require_non_negative(sim, name, declare(sim, name, 0.0, text), "none")
            for name, text in (
                ("mocap_latency_sec", "capture to publication (sim s)"),
                ("mocap_noise_m", "position noise, standard deviation (m)"),
                ("mocap_noise_rad", "yaw noise, standard deviation (rad)"),
            )
        )
        self.dropout = declare(sim, "mocap_dropout", 0.0, "chance a sample is lost")
        if not 0 <= self.dropout < 1:
            raise ParameterError(f"{where} 'mocap_dropout' must be in [0, 1), got {self.dropout}")
        self.latency_ns = round(latency * 1e9)
        self.rng = np.random.default_rng(declare(sim, "mocap_seed", 0, "seed of the noise and the dropouts"))
        self._pubs: dict[str, Any] = {}
        self._queue: deque[tuple[int, str, PoseStamped]] = deque()
        self.dropped = 0

    def add(self, name: str) -> None:
        self._pubs[name] = self.sim.create_publisher(
            PoseStamped, MOCAP_TOPIC.format(name=name), qos_profile_sensor_data
        )

    def tick(self, ticks: int) -> None:
        """At a sample's tick capture every robot; publish what is due."""
        now = self.sim.sim_time_ns
        if ticks % self.every == 0:
            for name in self._pubs:
                if self.dropout and self.rng.random() < self.dropout:
                    self.dropped += 1
                    continue
                self._queue.append((now + self.latency_ns, name, self._capture(name)))
        while self._queue and self._queue[0][0] <= now:
            _, name, msg = self._queue.popleft()
            publish_counted(self._pubs[name], msg, self.sim.published)

    def _capture(self, name: str) -> PoseStamped:
        s = self.sim.world.state(name)
        dims = self.sim.model.dims  # a ground robot's height is no measurement
        dx, dy, dz = (*self.rng.normal(0.0, self.noise_m, dims), 0.0)[:3] if self.noise_m else (0.0, 0.0, 0.0)
        yaw = s.yaw + (self.rng.normal(0.0, self.noise_rad) if self.noise_rad else 0.0)
        msg = PoseStamped()
        msg.header.stamp = self.sim.stamp()
        msg.header.frame_id = WORLD_FRAME
        p = msg.pose.position
        p.x, p.y, p.z = s.x + dx, s.y + dy, s.z + dz
        q = msg.pose.orientation
        q.x, q.y, q.z, q.w = euler_quaternion(s.roll, s.pitch, yaw)  # a flyer's tilt too
        return msg

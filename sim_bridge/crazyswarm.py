"""Crazyswarm2's server for the simulator's flyers, as ``crazyflie_server`` serves real
Crazyflies (IMRCLab/crazyswarm2), so that a client of it flies these unchanged.

Per flyer ``<name>`` (``cf0``...): ``/<name>/cmd_full_state``
(``crazyflie_interfaces/msg/FullState``) and ``/<name>/cmd_hover`` (``Hover``: a
velocity in the heading's frame at a height) in; ``/<name>/pose``
(``geometry_msgs/PoseStamped``, frame ``world``, its full attitude) and the same as
``world -> <name>`` on ``/tf`` out, at ``pose_rate_hz`` of sim time (Crazyswarm2's
default logging rate, 10 Hz, unless told); the services ``/<name>/takeoff``,
``/<name>/land`` and ``/<name>/go_to`` (``crazyflie_interfaces/srv``: a height or a
goal, and a duration: 0 for the world's own speeds, see :mod:`sim_bridge.flyers`),
and ``/all/takeoff``, ``/all/land``
and ``/all/go_to`` for the team; ``/<name>/notify_setpoints_stop`` is answered (a
high-level command here always takes over from setpoints). A request for a group (``group_mask`` not 0) moves
nobody: these flyers belong to no group. A request that makes no sense (a takeoff
height that is not positive, a negative duration, a goal lower than
:data:`MIN_GOAL_Z_M`) is refused in the log, and nobody moves.

:class:`CrazyswarmPort` is the simulator's port for flyers (:mod:`sim_bridge.ports`):
the server, a takeoff as each is spawned, and their flights' figures.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from crazyflie_interfaces.msg import FullState, Hover
from crazyflie_interfaces.srv import GoTo, Land, NotifySetpointsStop, Takeoff
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription
from tf2_msgs.msg import TFMessage

from choirbot.core.frames import euler_quaternion
from choirbot.core.robots import CRAZYSWARM_POSE_RATE_HZ
from choirbot.errors import ParameterError
from choirbot.ros.commands import full_state_values
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, declare_positive, require_non_negative
from choirbot.ros.qos import PUBLISHER_DEPTH, publish_counted
from choirbot.ros.spin import log_counts

from .figures import FLIGHT
from .mocap import WORLD_FRAME
from .options import whole_ratio
from .ports import CommandPort, PortHost
from .world import FlyingWorld

#: Crazyswarm2's name for the whole team's services.
ALL = "all"
#: The lowest a ``go_to`` may take a flyer (m): lower, its body would fly into the floor.
MIN_GOAL_Z_M = 0.05


class CrazyswarmServer:
    """The server's topics and services on ``node`` (the simulator), for the flyers of ``world``.

    :param on_setpoint: called with a flyer's name and its setpoint's numbers (a
        position and a velocity, and an acceleration if it has one).
    :param published: the node's count of messages published, by topic.
    """

    def __init__(self, node: LeanNode, world: FlyingWorld, on_setpoint: Callable[..., None],
                 published: Any, stamp: Callable[[], Any]) -> None:  # fmt: skip
        self.node, self.world, self.on_setpoint, self.published, self.stamp = node, world, on_setpoint, published, stamp
        self._pose_pubs: dict[str, Any] = {}
        self._tf_pub = node.create_publisher(TFMessage, "/tf", PUBLISHER_DEPTH)
        self._serve(f"/{ALL}", None)

    def add(self, name: str, qos: QoSProfile | int = 10, options: dict | None = None) -> Subscription:
        """A flyer spawned: its setpoints (taken with ``qos`` and the subscription's
        ``options``: their subscription is returned), its pose, its services."""
        n = self.node
        setpoint = lambda msg: self.on_setpoint(name, *full_state_values(msg))  # noqa: E731
        setpoints = n.create_subscription(FullState, f"/{name}/cmd_full_state", setpoint, qos, **(options or {}))
        n.create_subscription(Hover, f"/{name}/cmd_hover", lambda msg: self._hover(name, msg), 10)
        self._pose_pubs[name] = n.create_publisher(PoseStamped, f"/{name}/pose", PUBLISHER_DEPTH)
        self._serve(f"/{name}", name)
        # the setpoints give way to the high-level commands: here they always do
        n.create_service(NotifySetpointsStop, f"/{name}/notify_setpoints_stop", lambda req, res: res)
        return setpoints

    def _hover(self, name: str, msg: Hover) -> None:
        """A hover setpoint (a teleoperator's, Crazyswarm2's ``vel_mux``): a velocity in
        the heading's frame at a height, flown from where the flyer is. Its yaw rate is
        not taken: these flyers hold their heading."""
        s = self.world.state(name)
        c, si = math.cos(s.yaw), math.sin(s.yaw)
        self.on_setpoint(name, s.x, s.y, msg.z_distance, c * msg.vx - si * msg.vy, si * msg.vx + c * msg.vy, 0.0)

    def _serve(self, prefix: str, name: str | None) -> None:
        n = self.node
        n.create_service(Takeoff, f"{prefix}/takeoff", lambda req, res: self._takeoff(name, req, res))
        n.create_service(Land, f"{prefix}/land", lambda req, res: self._land(name, req, res))
        n.create_service(GoTo, f"{prefix}/go_to", lambda req, res: self._go_to(name, req, res))

    def publish_poses(self) -> None:
        """Every flyer's pose on ``/<name>/pose``, and all of them on /tf in one message."""
        stamp, transforms = self.stamp(), []
        for name, pub in self._pose_pubs.items():
            s = self.world.state(name)
            msg = PoseStamped()
            msg.header.stamp, msg.header.frame_id = stamp, WORLD_FRAME
            p, q = msg.pose.position, msg.pose.orientation
            p.x, p.y, p.z = s.x, s.y, s.z
            q.x, q.y, q.z, q.w = euler_quaternion(s.roll, s.pitch, s.yaw)
            publish_counted(pub, msg, self.published)
            tf = TransformStamped(header=msg.header, child_frame_id=name)
            t = tf.transform.translation
            t.x, t.y, t.z = p.x, p.y, p.z
            tf.transform.rotation = q
            transforms.append(tf)
        if transforms:
            publish_counted(self._tf_pub, TFMessage(transforms=transforms), self.published)

    def _flyers(self, name: str | None, what: str, group_mask: int, *numbers: tuple[str, float, bool]) -> list[str]:
        """The flyers a request moves (``name``'s, or the team's), or none if it is
        refused: ``numbers`` are (field, value, whether it is right)."""
        who = name or ALL
        bad = [f"{field} = {value:g}" for field, value, right in numbers if not (math.isfinite(value) and right)]
        log = self.node.get_logger()
        if bad:
            log.error(f"[{who}] {what} refused: {', '.join(bad)}")
            return []
        if group_mask:
            log.warning(f"[{who}] {what} for group mask {group_mask}: these flyers are in no group, none moves")
            return []
        log.info(f"[{who}] {what} at t = {self.world.time:.2f} s")
        return [name] if name is not None else self.world.names

    def _takeoff(self, name: str | None, req: Takeoff.Request, res: Takeoff.Response) -> Takeoff.Response:
        duration = _seconds(req.duration)
        what = f"takeoff(height={req.height:g} m, duration={duration:g} s)"
        for flyer in self._flyers(name, what, req.group_mask, ("height", req.height, req.height > 0),
                                  ("duration", duration, duration >= 0)):  # fmt: skip
            self.world.takeoff(flyer, req.height, duration)
        return res

    def _land(self, name: str | None, req: Land.Request, res: Land.Response) -> Land.Response:
        duration = _seconds(req.duration)
        what = f"land(height={req.height:g} m, duration={duration:g} s)"
        for flyer in self._flyers(name, what, req.group_mask, ("height", req.height, req.height >= 0),
                                  ("duration", duration, duration >= 0)):  # fmt: skip
            self.world.land(flyer, req.height, duration)
        return res

    def _go_to(self, name: str | None, req: GoTo.Request, res: GoTo.Response) -> GoTo.Response:
        duration, g = _seconds(req.duration), req.goal
        what = f"go_to(goal=({g.x:g}, {g.y:g}, {g.z:g}) m, yaw={req.yaw:g} rad, duration={duration:g} s" + (
            ", relative)" if req.relative else ")"
        )
        # where each flyer would end up: none lower than MIN_GOAL_Z_M (into the floor)
        lowest = min((self.world.state(f).z for f in ([name] if name else self.world.names)), default=0.0)
        end_z = lowest + g.z if req.relative else g.z
        numbers = [("goal.x", g.x, True), ("goal.y", g.y, True), ("goal.z", g.z, end_z >= MIN_GOAL_Z_M),
                   ("yaw", req.yaw, True), ("duration", duration, duration >= 0)]  # fmt: skip
        for flyer in self._flyers(name, what, req.group_mask, *numbers):
            self.world.go_to(flyer, (g.x, g.y, g.z), duration, yaw=req.yaw, relative=req.relative)
        return res


def _seconds(duration: Any) -> float:
    return duration.sec + duration.nanosec * 1e-9


class CrazyswarmPort(CommandPort):
    """The simulator's flyers, served by a :class:`CrazyswarmServer`: their poses at
    ``pose_rate_hz`` of sim time (Crazyswarm2's 10 Hz by default), and as each is
    spawned a takeoff to its height of ``takeoff_heights_m`` (one for every flyer, or
    one for each of ``spawn_namespaces``; 0: it waits on the floor for a takeoff call)."""

    def __init__(self, host: PortHost) -> None:
        super().__init__(host)
        node = host.node
        self.takeoff_heights = _declare_takeoff_heights(node)
        pose_rate = declare_positive(
            node, "pose_rate_hz", CRAZYSWARM_POSE_RATE_HZ, "each flyer's /<name>/pose per sim second"
        )
        rates = {"clock_rate_hz": host.options.clock_rate_hz, "pose_rate_hz": pose_rate}
        self._pose_every = whole_ratio(node, rates, "clock_rate_hz", "pose_rate_hz")
        self.server = CrazyswarmServer(node, host.world, host.on_command, host.published, host.stamp)

    def add(self, name: str, qos: QoSProfile | int, options: dict[str, Any]) -> Subscription:
        setpoints = self.server.add(name, qos, options)
        height = self.takeoff_heights.get(name, self.takeoff_heights[""])
        if height > 0:
            self.host.world.takeoff(name, height)
        return setpoints

    def tick(self, ticks: int) -> None:
        if ticks % self._pose_every == 0:
            self.server.publish_poses()

    def report(self) -> None:
        """Each flyer's flight phases, and the physics steps with a motor's thrust clamped."""
        world = self.host.world
        phases = {name: world.phases(name) for name in world.names}
        log_counts(self.host.node, FLIGHT, {**phases, "clamped_motor_steps": world.clamped_motors})


def _declare_takeoff_heights(node: LeanNode) -> dict[str, float]:
    """Where each flyer takes off to as it is spawned (m), by name (the empty name: any other's)."""
    heights = declare(node, "takeoff_heights_m", [0.0], "flyers take off to these heights (m) as spawned; "
                      "0: wait on the floor for a takeoff call")  # fmt: skip
    for h in heights:
        require_non_negative(node, "takeoff_heights_m", h, "wait for a takeoff call")
    if len(heights) == 1:
        return {"": heights[0]}
    names = node._parameter_overrides.get("spawn_namespaces")
    names = list(names.value) if names is not None else []
    if len(heights) != len(names):
        raise ParameterError(f"{node.get_fully_qualified_name()}: parameter 'takeoff_heights_m' must hold one "
                             f"height, or one per robot of 'spawn_namespaces' ({len(names)}), "
                             f"got {len(heights)}")  # fmt: skip
    return {"": heights[0], **dict(zip(names, heights, strict=True))}

"""What the simulator offers one robot of a model (:attr:`RobotModel.port
<choirbot.core.robots.RobotModel.port>`): its command subscribed, read with the
model's codec (:func:`choirbot.ros.commands.codec_for`) and handed to the world as
numbers, and whatever else the real robot's own software would serve. So the
simulator need not know which robot it simulates: it asks the port.

:class:`CommandPort` serves any robot that takes its command on one topic;
:class:`WheeledPort` adds a TurtleBot3's board, and
:class:`sim_bridge.crazyswarm.CrazyswarmPort` serves flyers as Crazyswarm2 does.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from builtin_interfaces.msg import Time as TimeMsg
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from choirbot.core.unicycle import quantize_command
from choirbot.ros.commands import Codec, codec_for, declare_stamped
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare, require_non_negative

from .options import SimulatorOptions
from .world import World


@dataclass(frozen=True)
class PortHost:
    """What a port is given of the simulator (:class:`sim_bridge.simulator.Simulator`)."""

    node: LeanNode  # the simulator's node: subscriptions, services, parameters, the log
    world: World
    options: SimulatorOptions
    #: ``(name, *numbers)``: a robot's command's numbers, for the world (checked there).
    on_command: Callable[..., None]
    published: Counter[str]  # messages published, by topic
    stamp: Callable[[], TimeMsg]  # the current sim time, as a message's stamp


class RobotPort(Protocol):
    """A port, made from its :class:`PortHost`: a model's ``port`` names its class."""

    #: The codec of the robot's command; behind a watchdog, the agent's last node sends
    #: the signed twin of its :attr:`twin_of` (:data:`choirbot.ros.signed.TWINS`).
    codec: Codec

    def add(self, name: str, qos: QoSProfile | int, options: dict[str, Any]) -> Subscription:
        """Robot ``name`` spawned: its command's subscription (``qos``, and ``options``
        for ``create_subscription``: liveliness events), returned, and what else it is served."""
        ...

    def applied(self, command: tuple[float, ...]) -> tuple[float, ...]:
        """What the robot itself makes of a (finite) command before it moves by it."""
        ...

    def tick(self, ticks: int) -> None:
        """The world has stepped to clock tick ``ticks``: publish what is due."""
        ...

    def report(self) -> None:
        """Log the robots' own figures (:func:`choirbot.ros.spin.log_counts`), at shutdown."""
        ...


class CommandPort:
    """A robot that takes its model's command on its command topic, and moves by it as
    it comes: ``/<name>/<command_topic>``, serialized (:mod:`choirbot.ros.cdr`: a
    command per robot and step), TwistStamped with ``enable_stamped_cmd_vel`` for a
    model that may take it (:attr:`~choirbot.core.robots.RobotModel.stampable`)."""

    def __init__(self, host: PortHost) -> None:
        self.host = host
        model = host.options.model
        self.codec = codec_for(model, model.command_topic)
        self.stamped = model.stampable and declare_stamped(host.node)
        self._kind = self.codec.kind(self.stamped)

    def add(self, name: str, qos: QoSProfile | int, options: dict[str, Any]) -> Subscription:
        host, codec, stamped = self.host, self.codec, self.stamped
        topic = f"/{name}/{host.options.model.command_topic}"
        on_data = lambda data: host.on_command(name, *codec.read(data, stamped))  # noqa: E731
        return host.node.create_subscription(self._kind, topic, on_data, qos, raw=True, **options)

    def applied(self, command: tuple[float, ...]) -> tuple[float, ...]:
        return command

    def tick(self, ticks: int) -> None:
        """Nothing is due: the simulator publishes every robot's odometry."""

    def report(self) -> None:
        """Nothing of its own to report."""


class WheeledPort(CommandPort):
    """A TurtleBot3: its (v, w) commands handled on the way as its board handles them,
    ``command_step`` (m/s and rad/s; 0.01 on a TurtleBot3, 0: exact) and the firmware's
    limits ``firmware_max_linear``/``firmware_max_angular`` (0: the model's)."""

    def __init__(self, host: PortHost) -> None:
        super().__init__(host)
        node = host.node
        self.step = require_non_negative(
            node,
            "command_step",
            declare(node, "command_step", 0.0, "commands truncated to multiples of this (0: exact)"),
            "exact",
        )
        self.v_max, self.w_max = (
            require_non_negative(
                node,
                f"firmware_max_{kind}",
                declare(node, f"firmware_max_{kind}", 0.0, f"firmware {kind} speed limit (0: the model's)"),
                "the model's limit",
            )
            or math.inf
            for kind in ("linear", "angular")
        )
        #: Whether its board changes anything (the real TurtleBot3's profile): else a
        #: command goes to the world as it came, with no work per command and step.
        self.board = bool(self.step) or math.isfinite(self.v_max) or math.isfinite(self.w_max)

    def applied(self, command: tuple[float, ...]) -> tuple[float, ...]:
        """Clamped to the firmware's limits, then truncated to its step."""
        if not self.board:
            return command
        v, w = command
        v, w = min(max(v, -self.v_max), self.v_max), min(max(w, -self.w_max), self.w_max)
        return quantize_command(v, w, self.step) if self.step else (v, w)

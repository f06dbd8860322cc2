"""An agent's commands, signed on their way to its robot.

Between the nodes of one agent (guidance, controller, safety filter, the robot's
watchdog), a command travels as the signed twin of its standard message
(``choirbot_interfaces/SignedVector3``, ``SignedTwist``, ``SignedFullState``): the
standard message's fields, in its order, then a sequence number and a tag under the
team's key (:mod:`choirbot.core.auth`), which the next node checks before it acts on
it. So a participant on the domain that is not of the team cannot drive a robot
through its agent: a forged, altered, replayed or reordered command is dropped and
counted. Only the last hop is the standard message (``cmd_vel``, ``cmd_full_state``,
an integrator's ``velocity``), as the robot itself takes it.

A twin's bytes are the standard message's (each ends in float64s, so no padding comes
between), then the 40-byte trailer: anything that reads the standard message from
bytes reads the twin unchanged (:func:`choirbot.ros.cdr.read_vector3`,
``deserialize_message``), and a twin is a TwistStamped's even where the robot takes
Twist.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

from choirbot_interfaces.msg import SignedFullState, SignedTwist, SignedVector3
from crazyflie_interfaces.msg import FullState
from geometry_msgs.msg import TwistStamped, Vector3
from rclpy.node import Node
from rclpy.serialization import serialize_message

from choirbot.core.auth import SequenceNumbers, TopicMac, Verifier, sign, team_key
from choirbot.ros.cdr import with_trailer
from choirbot.ros.figures import REJECTED_COMMANDS
from choirbot.ros.group_commands import CommandBatch
from choirbot.ros.params import declare
from choirbot.ros.qos import OVERRIDABLE, TEAM_QOS, publish_counted
from choirbot.ros.spin import log_counts

#: Each standard command's signed twin.
TWINS: dict[type, type] = {Vector3: SignedVector3, TwistStamped: SignedTwist, FullState: SignedFullState}
#: A reader keeps as many commands as a writer (a burst of forged ones cannot push a
#: true one out of its history before it is taken), and gets those it missed.
QOS = TEAM_QOS
#: The ROS parameter :func:`declare_signed_output` declares.
SIGNED_PARAMETER = "signed_output"


def declare_signed_output(node: Node, default: bool = False) -> bool:
    """The node's ``signed_output``: its commands go to another node of its agent
    (signed twins), not to the robot (the standard message). By default, where they go
    in the common case: a guidance's to its controller, a controller's to the robot."""
    return declare(node, SIGNED_PARAMETER, default, "commands go to another node of this agent, signed")


class CommandPublisher:
    """Publishes a node's commands on ``topic``: the standard ``kind``, or with
    ``signed`` its signed twin (``kind`` a TwistStamped, not a Twist, then).

    A node made with a ``command_batch`` (the last stage of an agent of a batched group:
    :class:`choirbot.ros.group_commands.CommandBatch`) also hands each command to its
    group's, and publishes it itself only if its robot is exposed (else ``publisher`` is
    None: a large team's thousand unread topics are not made)."""

    def __init__(self, node: Node, kind: type, topic: str, signed: bool) -> None:
        self.signed = signed
        batch: CommandBatch | None = getattr(node, "command_batch", None)
        #: Also handed each serialized command (the group's); None: only published.
        self.batch = None if batch is None else batch.sender(stamped=kind is TwistStamped)
        own = signed or batch is None or batch.own_topic  # a signed command goes to the agent's next stage
        self.publisher = node.create_publisher(TWINS[kind] if signed else kind, topic, TEAM_QOS,
                                               qos_overriding_options=OVERRIDABLE) if own else None  # fmt: skip
        key = team_key() if signed else None
        self._mac = None if key is None else TopicMac(key, self.publisher.topic_name)
        self._sequence = SequenceNumbers()

    def publish(self, msg: Any, counts: Counter[str]) -> None:
        """Publish ``msg`` (a message of the standard type, or its bytes), counted in ``counts``."""
        if self.signed:
            data = msg if isinstance(msg, bytes) else serialize_message(msg)
            msg = sign(self._mac, with_trailer(data, self._sequence.take()))
        if self.publisher is not None:
            publish_counted(self.publisher, msg, counts)
        if self.batch is not None:
            self.batch(msg if isinstance(msg, bytes) else serialize_message(msg))


class CommandSubscription:
    """Takes the signed twins of ``kind`` on ``topic`` from the node before this one:
    each checked under the team's key (none: each taken), then handed to ``callback``
    as bytes, which read as the standard message. Drops are counted by reason."""

    def __init__(self, node: Node, kind: type, topic: str, callback: Callable[[bytes], None]) -> None:
        self._node, self._callback = node, callback
        self.subscription = node.create_subscription(TWINS[kind], topic, self._on_message, QOS, raw=True)
        self.topic = self.subscription.topic_name
        key = team_key()
        self._verifier = None if key is None else Verifier(key, self.topic)
        #: Commands dropped, by reason (:mod:`choirbot.core.auth`).
        self.rejections: Counter[str] = Counter()

    def _on_message(self, data: bytes) -> None:
        reason = "" if self._verifier is None else self._verifier.check(data)
        if reason:
            self.rejections[reason] += 1
            self._node.get_logger().warning(
                f"dropped a command on {self.topic}: {reason} ({self.rejections.total()} dropped so far)",
                throttle_duration_sec=5.0,
            )
            return
        self._callback(data)

    def report(self) -> None:
        """Log and hand over what was dropped, if anything (figures of
        :data:`~choirbot.ros.figures.REJECTED_COMMANDS`, by topic)."""
        if self.rejections:
            log_counts(self._node, REJECTED_COMMANDS, {self.topic: dict(sorted(self.rejections.items()))})

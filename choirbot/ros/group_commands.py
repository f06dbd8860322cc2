"""A group's robots' commands, to the simulator in one message a step: the ``groups``
layout's batched command (choirbot_interfaces/TeamCommand on ``/group_<g>/commands``).

Each agent's last stage hands its robot's command here (:class:`CommandBatch`), read
into numbers by the robot's codec; an exposed robot's (every robot's of a small team,
the chosen few of a large one: :attr:`choirbot.runner.plan.Plan.exposed`) also goes on
the robot's own topic, as its standard message, so that ``topic echo`` hears it. Once
every robot of the group whose agent is still here has given one, the group sends
them all; so the simulator takes a message per group and step instead
of one per robot (each a wake-up of its executor, whose wait set held every robot's
command subscription and its liveliness handler). A robot that holds the others back
(no command of the group's has come for :data:`FLUSH_SEC`) lets what is in go, and the
rest of the step's go as soon as they are in. (Timed from the first command of a step
instead, a group of a thousand agents that took longer than that to command sent
every step in two parts, the second one a timer's period later.) In lockstep the simulator
integrates a step once every robot's command for it is in, however they came, so
trajectories are those of any layout.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from choirbot_interfaces.msg import TeamCommand
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.serialization import serialize_message

from choirbot.ros.commands import Codec
from choirbot.ros.qos import TEAM_QOS, publish_counted

#: Wall seconds a group's message waits for another robot's command before what is in goes.
FLUSH_SEC = 0.05


def group_command_topic(group: int) -> str:
    """Where group ``group`` sends its robots' commands."""
    return f"/group_{group}/commands"


class GroupCommands:
    """The commands of group ``group``'s robots (``robots``: by agent id, each agent's),
    read by their model's ``codec``, sent together from the node :meth:`attach` gives it."""

    def __init__(self, group: int, robots: Mapping[int, str], codec: Codec) -> None:
        self.topic = group_command_topic(group)
        self.codec, self.robots = codec, dict(robots)
        zero = codec.zero(False, None)  # how many numbers a command has
        self.width = len(codec.read(zero if isinstance(zero, bytes) else serialize_message(zero), False))
        self._waiting = set(self.robots.values())  # those whose agents are here
        self._pending: dict[str, Sequence[float]] = {}
        self._sent: set[str] = set()  # the robots whose commands of this step went already
        self._last_at = 0.0
        self._publisher: Publisher | None = None
        self._published: Counter[str] = Counter()

    def attach(self, node: Node, published: Counter[str]) -> None:
        """Send from ``node``, each message counted in ``published``."""
        self._publisher = node.create_publisher(TeamCommand, self.topic, TEAM_QOS)
        self._published = published

    def sender(self, agent: int, stamped: bool) -> Callable[[bytes], None]:
        """What agent ``agent``'s last stage hands its robot's serialized command to
        (TwistStamped, if ``stamped``)."""
        robot, read = self.robots[agent], self.codec.read
        return lambda data: self.put(robot, read(data, stamped))

    def put(self, robot: str, command: Sequence[float]) -> None:
        """Robot ``robot``'s newest command; the group's go once every robot's of the
        step is in or out (a robot whose command went already has begun the next step)."""
        if robot in self._sent:
            self._sent.clear()
        self._last_at = time.monotonic()
        self._pending[robot] = command
        if self._complete():
            self.flush()

    def _complete(self) -> bool:
        return self._waiting <= self._pending.keys() | self._sent

    def gone(self, agent: int) -> None:
        """Agent ``agent`` has gone (a fault): its robot is not waited for any more."""
        self._waiting.discard(self.robots.get(agent))
        if self._pending and self._complete():
            self.flush()

    def tick(self) -> None:
        """What is in goes once no command has come for :data:`FLUSH_SEC`."""
        if self._pending and time.monotonic() - self._last_at >= FLUSH_SEC:
            self.flush()

    def flush(self) -> None:
        if self._publisher is None:
            raise RuntimeError("GroupCommands.flush: no node yet (GroupCommands.attach)")
        msg = TeamCommand(names=list(self._pending), width=self.width)
        msg.values = [v for command in self._pending.values() for v in command]
        self._sent |= self._pending.keys()
        if self._waiting <= self._sent:  # the step's are all out
            self._sent.clear()
        self._pending.clear()
        publish_counted(self._publisher, msg, self._published)


@dataclass(frozen=True)
class CommandBatch:
    """What agent ``agent``'s last stage hands its robot's commands to: group
    ``commands``; with ``own_topic``, the robot's own topic has them too (a node given
    one makes no publisher of its robot's command otherwise:
    :class:`choirbot.ros.signed.CommandPublisher`)."""

    commands: GroupCommands
    agent: int
    own_topic: bool = True

    def sender(self, stamped: bool) -> Callable[[bytes], None]:
        return self.commands.sender(self.agent, stamped)

"""Which robots the simulator may spawn, and where: a ``/spawn_robot`` request's checks,
and the team its parameters spawn with the world (``spawn_namespaces``,
``spawn_poses``, ``lockstep_senders``, ``command_batches``, ``state_batches``,
``exposed``), as a
Gazebo world file's models are: a team of a thousand costs no thousand service calls,
and its overlaps are checked at once.
"""

from __future__ import annotations

import math
from collections.abc import Container, Iterator
from dataclasses import dataclass

import numpy as np
from choirbot_interfaces.srv import SpawnRobot
from rclpy.exceptions import InvalidNamespaceException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.validate_namespace import validate_namespace

from choirbot.errors import ParameterError
from choirbot.ros.params import declare

from .world import World


def spawn_problem(request: SpawnRobot.Request, world: World, spawned: Container[str], radius: float,
                  check_overlap: bool = True) -> str:  # fmt: skip
    """Why ``request`` cannot be spawned in ``world`` beside the robots ``spawned`` (a
    name's membership at once: a team spawns robot by robot), of footprint ``radius``
    (with ``check_overlap``, it must overlap none of them); empty if it can."""
    name = request.robot_namespace.strip("/")
    if not all(math.isfinite(v) for v in (request.x, request.y, request.yaw)):
        return f"pose of {name!r} must be finite, got ({request.x}, {request.y}, {request.yaw})"
    try:
        validate_namespace("/" + name)
    except InvalidNamespaceException as exc:
        return f"robot_namespace {request.robot_namespace!r} is not a valid ROS namespace: {exc}"
    if name in spawned:
        return f"a robot with namespace {name!r} already exists"
    for other in world.names if check_overlap else ():
        s = world.state(other)
        gap = math.hypot(s.x - request.x, s.y - request.y)
        if gap < 2 * radius:
            return f"{name!r} at ({request.x:.3f}, {request.y:.3f}) " + overlap(other, gap, radius)
    return ""


def overlap(other: str, gap: float, radius: float) -> str:
    """Why a robot ``gap`` metres from ``other`` cannot be spawned."""
    return f"would overlap {other!r} ({gap:.3f} m apart, less than two footprint radii = {2 * radius:g} m)"


@dataclass(frozen=True)
class SpawnList:
    """The robots to spawn at start: ``spawn_namespaces`` at ``spawn_poses`` (x, y, yaw
    of each, in a row), and per robot the topic of its agent's last node whose
    liveliness counts in lockstep, when it is not the robot's command's own
    (``lockstep_senders``: a watchdog of the robot's, in the simulator's process, stands
    between them), and the topics its commands come on and its state goes on with its
    group's, when they do (``command_batches``: choirbot_interfaces/TeamCommand,
    :mod:`choirbot.ros.group_commands`; ``state_batches``: TeamState,
    :mod:`choirbot.ros.group_states`); of those whose state goes with their group's,
    the robots whose odometry also goes on its own topic (``exposed``: a large team's
    few, so that ``topic echo`` hears them; the others' odometry is their group's
    alone, ``hidden``)."""

    names: list[str]
    poses: np.ndarray  # a row (x, y, yaw) per robot
    senders: dict[str, str]
    command_batches: dict[str, str]
    state_batches: dict[str, str]
    hidden: frozenset[str] = frozenset()

    @classmethod
    def declared(cls, node: Node) -> SpawnList | None:
        """The list ``node``'s parameters give, or None without ``spawn_namespaces``.

        :raises ParameterError: for poses that do not match the names.
        """
        if "spawn_namespaces" not in node._parameter_overrides:
            return None
        names = declare(node, "spawn_namespaces", Parameter.Type.STRING_ARRAY, "robots to spawn at start")
        senders = declare(
            node, "lockstep_senders", [""], "per robot: the topic of its agent's last node, if not its own"
        )
        poses = declare(node, "spawn_poses", Parameter.Type.DOUBLE_ARRAY, "x, y, yaw of each robot to spawn")
        if len(poses) != 3 * len(names):
            raise ParameterError(
                f"{node.get_fully_qualified_name()}: parameter 'spawn_poses' must hold 3 numbers (x, y, yaw) per "
                f"robot of 'spawn_namespaces' ({len(names)} robots: {3 * len(names)} numbers), got {len(poses)}"
            )
        senders = {name: topic for name, topic in zip(names, senders, strict=False) if topic}
        batches = [
            {name: topic for name, topic in zip(names, declare(node, parameter, [""], text), strict=False) if topic}
            for parameter, text in (
                ("command_batches", "per robot: the topic of its group's commands, if any"),
                ("state_batches", "per robot: the topic of its group's states, if any"),
            )
        ]
        exposed = declare(node, "exposed", [""], "of the robots with a state batch, those with odometry of their own")
        hidden = frozenset(batches[1]) - frozenset(exposed)
        return cls(list(names), np.reshape(poses, (-1, 3)), senders, *batches, hidden=hidden)

    def requests(self, fqn: str, radius: float) -> Iterator[SpawnRobot.Request]:
        """Each robot's request in turn, once checked against the spawn poses of those
        before it (so the world need not check it against every robot it holds).

        :raises ParameterError: for a robot that would overlap one before it (``fqn``: the node's name).
        """
        xy = self.poses[:, :2]
        for k, (x, y, yaw) in enumerate(self.poses.tolist()):
            gaps = np.hypot(*(xy[:k] - xy[k]).T) if k else np.array([np.inf])
            close = int(np.argmin(gaps))
            if gaps[close] < 2 * radius:
                raise ParameterError(f"{fqn}: cannot spawn {self.names[k]!r} at ({x:.3f}, {y:.3f}): it "
                                     + overlap(self.names[close], float(gaps[close]), radius))  # fmt: skip
            yield SpawnRobot.Request(robot_namespace=self.names[k], x=x, y=y, yaw=yaw)

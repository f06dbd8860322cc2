"""Run nodes the Jazzy way: init, spin, and shut down cleanly on Ctrl-C or SIGTERM.

Every entry point of the toolbox goes through :func:`run_nodes`, whatever number of
nodes its process hosts; a configuration error ends the process with its message
and exit code 2, not a traceback.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from .errors import ChoirbotError
from .executor import LeanExecutor

NodeFactory = Callable[[], Node]


#: How a node reports, when it shuts down, how many messages it published per topic;
#: the orchestrator reconciles these with what a recording holds.
PUBLISHED_PREFIX = "published message counts: "


def log_counts(node: Node, prefix: str, counts: dict[str, int]) -> None:
    """Log ``counts`` as one line, ``prefix`` then JSON, for :func:`read_counts`."""
    node.get_logger().info(prefix + json.dumps(dict(sorted(counts.items()))))


def read_counts(log_text: str, prefix: str) -> dict[str, int]:
    """The counts of every :func:`log_counts` line of ``prefix`` in a log."""
    counts: dict[str, int] = {}
    for line in log_text.splitlines():
        if prefix in line:
            counts.update(json.loads(line.split(prefix, 1)[1]))
    return counts


def log_published(node: Node, counts: dict[str, int]) -> None:
    log_counts(node, PUBLISHED_PREFIX, counts)


def run_nodes(factories: Sequence[NodeFactory], args: list[str] | None = None) -> int:
    """Create the nodes in one executor and spin until shutdown; return the exit code.

    One executor carries any number of agents as long as no callback blocks: lockstep
    guidance completes its rounds from callbacks (see
    :class:`~choirbot.guidance.DistributedControlGuidance`). A timer-driven guidance
    blocks while it waits for its neighbours: give each such agent a process of its own.
    """
    try:
        rclpy.init(args=args)
    except _rclpy.RCLError as exc:  # e.g. a malformed --ros-args or an unreadable --params-file
        print(f"error: cannot start ROS: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    nodes: list[Node] = []
    executor: SingleThreadedExecutor | None = None
    try:
        nodes.extend(factory() for factory in factories)
        executor = LeanExecutor() if all(LeanExecutor.supports(n) for n in nodes) else SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        executor.spin()
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            rclpy.try_shutdown()
        except _rclpy.RCLError:  # rclpy's signal handler shut the context down at the same moment
            pass
        if executor is not None:
            executor.shutdown(timeout_sec=0)
        for node in nodes:
            node.destroy_node()
    return 0

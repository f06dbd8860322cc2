"""Run nodes the Jazzy way: init, spin, and shut down cleanly on Ctrl-C or SIGTERM.

Every entry point of the toolbox goes through :func:`run_nodes`, whatever number of
nodes its process hosts; a configuration error ends the process with its message and
exit code 2, not a traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from .errors import ChoirbotError

NodeFactory = Callable[[], Node]


def run_nodes(factories: Sequence[NodeFactory], args: list[str] | None = None) -> int:
    """Create the nodes in one executor and spin until shutdown; return the exit code."""
    try:
        rclpy.init(args=args)
    except _rclpy.RCLError as exc:  # e.g. a malformed --ros-args or an unreadable --params-file
        print(f"error: cannot start ROS: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    nodes: list[Node] = []
    executor = SingleThreadedExecutor()
    try:
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        executor.spin()
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0

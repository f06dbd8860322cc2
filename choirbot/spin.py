"""Run nodes the Jazzy way: init, spin, and shut down cleanly on Ctrl-C or SIGTERM.

Every entry point of the toolbox goes through :func:`run_node_groups`, whatever number
of nodes its process hosts; a configuration error ends the process with its message
and exit code 2, not a traceback.
"""

from __future__ import annotations

import json
import sys
import threading
import traceback
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from .errors import ChoirbotError

NodeFactory = Callable[[], Node]

#: How a node reports, when it shuts down, how many messages it published per topic;
#: the orchestrator reconciles these with what a recording holds.
PUBLISHED_PREFIX = "published message counts: "


def log_published(node: Node, counts: dict[str, int]) -> None:
    node.get_logger().info(PUBLISHED_PREFIX + json.dumps(dict(sorted(counts.items()))))


def read_published(log_text: str) -> dict[str, int]:
    """The counts of every :func:`log_published` line in a log."""
    counts: dict[str, int] = {}
    for line in log_text.splitlines():
        if PUBLISHED_PREFIX in line:
            counts.update(json.loads(line.split(PUBLISHED_PREFIX, 1)[1]))
    return counts


def run_nodes(factories: Sequence[NodeFactory], args: list[str] | None = None) -> int:
    """Create the nodes in one executor and spin until shutdown; return the exit code."""
    return run_node_groups([factories], args)


def run_node_groups(groups: Sequence[Sequence[NodeFactory]], args: list[str] | None = None) -> int:
    """Like :func:`run_nodes`, with one executor (and thread) per group of nodes.

    An agent's guidance blocks while it waits for its neighbours; agents sharing a
    process therefore each need an executor of their own.
    """
    try:
        rclpy.init(args=args)
    except _rclpy.RCLError as exc:  # e.g. a malformed --ros-args or an unreadable --params-file
        print(f"error: cannot start ROS: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    nodes: list[Node] = []
    executors = [SingleThreadedExecutor() for _ in groups]
    failures: list[BaseException] = []
    threads = [threading.Thread(target=_spin, args=(ex, failures), daemon=True) for ex in executors[1:]]
    try:
        for executor, group in zip(executors, groups, strict=True):
            for factory in group:
                nodes.append(factory())
                executor.add_node(nodes[-1])
        for thread in threads:
            thread.start()
        executors[0].spin()
        if failures:  # an agent's thread died: the whole process fails, so that its parent sees it
            return 1
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # First end every thread's spin loop (a shut-down context does), and only then
        # tear down executors and nodes: destroying what another thread still waits on crashes.
        try:
            rclpy.try_shutdown()
        except _rclpy.RCLError:  # rclpy's signal handler shut the context down at the same moment
            pass
        for thread in threads:
            thread.join(timeout=5.0)
        for executor in executors:
            executor.shutdown(timeout_sec=0)
        for node in nodes:
            node.destroy_node()
    return 0


def _spin(executor: SingleThreadedExecutor, failures: list[BaseException]) -> None:
    """A group's loop. It wakes at least every 0.1 s to see whether the context is gone:
    after shutdown nothing may ever wake its wait again (sim-time timers, silent peers)."""
    try:
        while executor.context.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    except BaseException as exc:  # noqa: BLE001 - a callback raised: report it and stop the process
        failures.append(exc)
        traceback.print_exc()
        rclpy.try_shutdown()

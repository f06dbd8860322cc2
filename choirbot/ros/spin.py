"""Run nodes the Jazzy way: init, spin, and shut down cleanly on Ctrl-C or SIGTERM.

Every entry point of the toolbox goes through :func:`run_nodes`, whatever number of
nodes its process hosts; a configuration error ends the process with its message
and exit code 2, not a traceback. On the signal, a process first delivers what it
published (:func:`deliver_published`), then shuts ROS down.
"""

from __future__ import annotations

import faulthandler
import json
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.signals import SignalHandlerOptions

from choirbot.errors import ChoirbotError
from choirbot.ros.executor import LeanExecutor
from choirbot.ros.figures import DESTROYED, NODES_UP, PUBLISHED, hand_over
from choirbot.ros.node import LeanNode
from choirbot.ros.qos import use_toolbox_dds_profile
from choirbot.ros.run_end import RUNNER_LEAVES_SEC, RunEndListener, dies_with_its_parent

NodeFactory = Callable[[], Node]


def log_counts(node: Node, kind: str, counts: dict) -> None:
    """Log ``counts`` as one line for the reader of the log, and hand them over to the
    run as figures of ``kind`` (:mod:`choirbot.ros.figures`)."""
    node.get_logger().info(f"{kind}: {json.dumps(dict(sorted(counts.items())))}")
    hand_over(kind, counts)


def log_published(node: Node, counts: dict[str, int]) -> None:
    log_counts(node, PUBLISHED, counts)


#: How long a process going down waits for its subscribers to acknowledge what it
#: published. A reader that missed a message gets it again at the writer's next
#: heartbeat (every 0.25 s with the toolbox's Fast DDS profile, see
#: :mod:`choirbot.ros.qos`); the runner gives a process 5 s to go down.
DELIVER_TIMEOUT_SEC = 3.0


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: Wall seconds a process may take to go down once it stops spinning (its robots
#: stopped, what it published delivered, ROS shut down). Past them it writes every
#: thread's stack to stderr (its log) and ends with exit code 1: a teardown that
#: deadlocks inside Fast DDS (eProsima/Fast-DDS#6502) must not outlive its run, least of
#: all where nobody stops it (an agent started by hand, or one whose runner was killed).
STOP_DEADLINE_SEC = 10.0


def init_with_stop_signals(args: list[str] | None = None) -> list[int]:
    """``rclpy.init``, with SIGINT and SIGTERM appended to the returned list instead of
    handled by rclpy: rclpy's handler shuts the context down at once, and a process
    whose context is down can no longer deliver what it published (see
    :func:`deliver_published`)."""
    use_toolbox_dds_profile(os.environ)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []

    def on_signal(signum: int, _frame) -> None:
        stop.append(signum)
        if len(stop) > 1:  # the second one cuts the delivery short; a third one ends the process
            for s in STOP_SIGNALS:
                signal.signal(s, signal.SIG_DFL)

    for signum in STOP_SIGNALS:
        signal.signal(signum, on_signal)
    return stop


def deliver_published(
    nodes: Sequence[Node], timeout_sec: float, give_up: Callable[[], bool] = lambda: False
) -> list[str]:
    """Wait until every reliable subscriber has acknowledged what ``nodes`` published;
    return the topics that were not (each node also logs its own).

    A subscriber that runs behind (a recorder on a busy machine) would otherwise lose
    the messages still in flight when their publisher's process exits. Gives up after
    ``timeout_sec`` (a subscriber whose process died is only forgotten after its lease
    expires) or when ``give_up()`` says so.
    """
    deadline = time.monotonic() + timeout_sec
    unacked: list[str] = []
    for node in nodes:
        mine = [pub.topic_name for pub in node.publishers if not _acked(pub, deadline, give_up)]
        if mine:
            node.get_logger().warning(
                f"going down before every subscriber acknowledged the last messages on {', '.join(mine)}"
            )
        unacked += mine
    return unacked


def _acked(pub: Publisher, deadline: float, give_up: Callable[[], bool]) -> bool:
    try:
        while not pub.wait_for_all_acked(Duration(seconds=max(0.0, min(0.1, deadline - time.monotonic())))):
            if give_up() or time.monotonic() >= deadline:
                return False
    except _rclpy.RCLError:  # a middleware that cannot tell: as good as unacknowledged
        return False
    return True


#: The signal on which a process removes the nodes it was told are a fault's victims
#: (``run_nodes(..., doomed=...)``): the runner's ``--kill-agent`` when the agent
#: shares its process with others.
KILL_NODES_SIGNAL = signal.SIGUSR1


def run_nodes(
    factories: Sequence[NodeFactory], args: list[str] | None = None, *, doomed: Sequence[int] = (),
    until_run_ends: bool = False,
) -> int:  # fmt: skip
    """Create the nodes in one executor and spin until SIGINT or SIGTERM (the exit code
    then 128 plus the signal's number, as a shell reports a process a signal ended: 130
    for Ctrl-C, so that whoever started it can tell) or, with ``until_run_ends``, the
    end of the run (:mod:`choirbot.ros.run_end`: the exit code then says whether it
    succeeded); deliver what they published, then shut down; return the exit code.

    One executor carries any number of agents: no callback of the toolbox's nodes
    blocks (a guidance completes its rounds from callbacks, see
    :class:`~choirbot.guidance.DistributedControlGuidance`). On the signal, every node
    with a ``stop_robot()`` method is asked to stop its robot, before the delivery.

    :param doomed: indices into ``factories`` of the nodes to destroy on
        :data:`KILL_NODES_SIGNAL`, while the others go on: on the network, the same as
        killing a process that held only those nodes (their topics go silent).
    """
    kill: list[int] = []
    if doomed:
        signal.signal(KILL_NODES_SIGNAL, lambda signum, _frame: kill.append(signum))
    try:
        stop = init_with_stop_signals(args)
    except _rclpy.RCLError as exc:  # e.g. a malformed --ros-args or an unreadable --params-file
        print(f"error: cannot start ROS: {exc}".splitlines()[0], file=sys.stderr)
        return 2
    nodes: list[Node] = []
    executor: SingleThreadedExecutor | None = None
    run_end: RunEndListener | None = None
    try:
        nodes.extend(factory() for factory in factories)
        hand_over(NODES_UP, {str(os.getpid()): time.monotonic()})
        victims = [nodes[k] for k in doomed]
        if until_run_ends:
            nodes.append(LeanNode(f"run_end_listener_{os.getpid()}", start_parameter_services=False,
                                  enable_rosout=False))  # fmt: skip
            run_end = RunEndListener(nodes[-1], watch_runner=not dies_with_its_parent())
        executor = LeanExecutor() if all(LeanExecutor.supports(n) for n in nodes) else SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        with _profiled():
            while not stop and not (run_end and run_end.ended):
                executor.spin_once(timeout_sec=0.1)  # a signal is seen within 0.1 s
                if kill and victims:
                    _destroy(executor, victims, nodes)
                    victims = []
        faulthandler.dump_traceback_later(STOP_DEADLINE_SEC, exit=True)
        ended = None if stop or run_end is None else run_end.ended  # the run's end, before any signal
        for node in nodes:  # a node that commands a robot stops it (real robots keep their last command)
            if hasattr(node, "stop_robot"):
                node.stop_robot()
        deliver_published(nodes, DELIVER_TIMEOUT_SEC, give_up=lambda: len(stop) > 1)  # a second signal: now
        if ended is not None and run_end.told:  # the runner leaves first (run_end.RUNNER_LEAVES_SEC)
            leave_by = time.monotonic() + RUNNER_LEAVES_SEC
            while not run_end.runner_left() and not stop and time.monotonic() < leave_by:
                executor.spin_once(timeout_sec=0.05)
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except ExternalShutdownException:
        pass
    else:
        if ended is not None:
            return ended[0]  # after the clean-up below
    finally:
        if not stop and not (run_end and run_end.ended):  # going down on an error: the same deadline
            faulthandler.dump_traceback_later(STOP_DEADLINE_SEC, exit=True)
        for node in nodes:  # every count in the log before the slow part (a big team's take seconds)
            if isinstance(node, LeanNode):
                node.report_once()
        rclpy.try_shutdown()
        if executor is not None:
            executor.shutdown(timeout_sec=0)
        for node in nodes:
            node.destroy_node()
    return 128 + stop[0] if stop else 0


#: Names a file prefix: each process of the toolbox profiles its spinning (cProfile)
#: and writes ``<prefix>.<pid>.prof`` when it stops (``scripts/bench_formation.py --profile``).
PROFILE_VARIABLE = "CHOIRBOT_PROFILE"


@contextmanager
def _profiled() -> Iterator[None]:
    prefix = os.environ.get(PROFILE_VARIABLE)
    if not prefix:
        yield
        return
    import cProfile

    profile = cProfile.Profile()
    profile.enable()
    try:
        yield
    finally:
        profile.disable()
        profile.dump_stats(f"{prefix}.{os.getpid()}.prof")


def _destroy(executor: SingleThreadedExecutor, victims: list[Node], nodes: list[Node]) -> None:
    """Fault injection: destroy ``victims`` at once, without delivering what they published."""
    names = ", ".join(n.get_fully_qualified_name() for n in victims)
    namespace = victims[0].get_namespace().strip("/")
    victims[0].get_logger().warning(f"fault injection: destroying {names} (signal {KILL_NODES_SIGNAL.name})")
    for node in victims:
        executor.remove_node(node)
        node.destroy_node()
        nodes.remove(node)
    hand_over(DESTROYED, {namespace: names})

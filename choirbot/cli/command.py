"""``choirbot``: run a scenario, and ros2cli's everyday verbs for machines without a ROS install.

    choirbot run SCENARIO.yaml [options]   run it end to end (``choirbot run --help``)
    choirbot sweep SWEEP.yaml [options]    many runs of it on Dask (``choirbot sweep --help``)
    choirbot topic list [-t]            choirbot topic echo TOPIC [TYPE] [--once]
    choirbot topic info TOPIC [-v]      choirbot topic hz TOPIC [--window N]
    choirbot node list                  choirbot topic bw TOPIC [--window N]
    choirbot plot RUN                   PNGs of a run's results folder (or of a bag)
    choirbot plot RUN RUN ... --out F.png   runs side by side (trajectories, distances)
    choirbot bag record -o FILE.mcap [-a | TOPIC ...]      choirbot bag info FILE.mcap
    choirbot view [--robot MODEL]       pybullet's window on a live run (its /team/markers)
    choirbot param list NODE            choirbot param get NODE NAME

Verbs, flags and output follow ``ros2 topic`` / ``ros2 node`` / ``ros2 param``. ``--run DIR`` joins the
DDS domain of a run (the runner writes ``DIR/ros_env.json``), or
``--domain-id`` a given domain; otherwise ``ROS_DOMAIN_ID`` applies as usual.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path

from choirbot.cli.bags import bag_info, bag_record
from choirbot.cli.display import plot, view
from choirbot.cli.nodes import node_list, param_get, param_list
from choirbot.cli.topics import topic_echo, topic_info, topic_list, topic_rate
from choirbot.errors import ChoirbotError


def parser() -> argparse.ArgumentParser:
    from choirbot.runner.isolation import CLI_VARIABLE

    # as the user calls it: python3 run.py, from the clone
    p = argparse.ArgumentParser(prog=os.environ.get(CLI_VARIABLE, "choirbot"), description=__doc__.split("\n\n")[0])
    p.add_argument("--run", type=Path, help="join the DDS domain of this results folder's run")
    p.add_argument("--domain-id", type=int, help="join this ROS_DOMAIN_ID")
    p.add_argument("--spin-time", type=float, default=1.0,
                   help="seconds to discover the graph first (1.0), then on until it stops changing")  # fmt: skip
    groups = p.add_subparsers(dest="group", required=True)
    groups.add_parser("run", help="run a scenario end to end (options: choirbot run --help)", add_help=False)
    groups.add_parser("sweep", help="many runs of a scenario on Dask (options: choirbot sweep --help)",
                      add_help=False)  # fmt: skip
    topic = groups.add_parser("topic", help="topics").add_subparsers(dest="verb", required=True)
    lst = topic.add_parser("list", help="list topics")
    lst.add_argument("-t", "--show-types", action="store_true", help="also show each topic's type")
    info = topic.add_parser("info", help="type, publishers and subscribers of a topic")
    info.add_argument("topic")
    info.add_argument("-v", "--verbose", action="store_true", help="nodes and QoS of every endpoint")
    echo = topic.add_parser("echo", help="print messages")
    echo.add_argument("topic")
    echo.add_argument("type", nargs="?", help="message type (default: the topic's)")
    echo.add_argument("--once", action="store_true", help="print one message and exit")
    for name in ("hz", "bw"):
        verb = topic.add_parser(name, help="message rate" if name == "hz" else "bandwidth")
        verb.add_argument("topic")
        verb.add_argument("--window", "-w", type=int, default=10000, help="messages in the sliding window")
        verb.add_argument("--max-reports", type=int, help="exit after this many reports (one a second)")
        verb.add_argument("--use-sim-time", action="store_true", help="time messages on /clock, not the wall")
    plot = groups.add_parser("plot", help="PNGs of a run: trajectories, its law's metric, distances, commands")
    plot.add_argument("run", type=Path, nargs="+", help="a run's results folder, or a bag (.mcap); several: compare")
    plot.add_argument("--scenario", type=Path, help="for a bag: its scenario (default: scenario.yaml beside it)")
    plot.add_argument(
        "--out", type=Path, help="where to write the PNGs (default: the results folder); comparing: the PNG"
    )
    bag = groups.add_parser("bag", help="record and inspect MCAP bags").add_subparsers(dest="verb", required=True)
    record = bag.add_parser("record", help="record topics to a rosbag2-compatible MCAP file")
    record.add_argument("topics", nargs="*", help="topics to record")
    record.add_argument("-a", "--all", action="store_true", help="record every topic, as it appears")
    record.add_argument("-o", "--output", type=Path, required=True, help="the .mcap file to write")
    record.add_argument("--use-sim-time", action="store_true", help="log times from /clock, as ros2 bag record's")
    bag.add_parser("info", help="summarise a bag").add_argument("bag_file", type=Path)
    view = groups.add_parser("view", help="pybullet's window on a live run: draws its /team/markers")
    view.add_argument("--robot", help="the robots' model (default: the --run's scenario's, or turtlebot3_burger)")
    groups.add_parser("node", help="nodes").add_subparsers(dest="verb", required=True).add_parser(
        "list", help="list nodes"
    )
    param = groups.add_parser("param", help="a node's parameters").add_subparsers(dest="verb", required=True)
    param.add_parser("list", help="list a node's parameters").add_argument("node_name")
    get = param.add_parser("get", help="a parameter's value")
    get.add_argument("node_name")
    get.add_argument("parameter_name")
    return p


def join_domain(args: argparse.Namespace) -> None:
    """Set the DDS environment before rclpy starts, from ``--run`` or ``--domain-id``."""
    from choirbot.runner.isolation import ROS_ENV_FILE

    if args.run is not None:
        path = args.run / ROS_ENV_FILE
        try:
            os.environ.update(json.loads(path.read_text()))
        except OSError:
            raise ChoirbotError(f"{path} not found: is {args.run} the results folder of a run?") from None
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    from choirbot.ros.qos import use_toolbox_dds_profile

    use_toolbox_dds_profile(os.environ)


def main(argv: list[str] | None = None) -> int:
    # A stop signal before a tool can take it (importing and starting rclpy takes seconds
    # on a loaded machine) waits until it can: SIGTERM would end the process at once,
    # and a half-made rclpy object printed its destructor's traceback.
    signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        return _main(argv)
    finally:
        _take_stop_signals()


def _take_stop_signals() -> None:
    """From now on a stop signal is taken (a pending one at once)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def _main(argv: list[str] | None) -> int:
    args, rest = parser().parse_known_args(argv)
    if args.group not in {group for group, _ in VERBS}:
        _take_stop_signals()  # the others take them as Python does, or with their own handlers
    if args.group == "run":  # what follows is the runner's, --help included (choirbot.cli.run)
        from choirbot.cli.run import main as run

        return run(rest)
    if args.group == "sweep":
        from choirbot.cli.sweep import main as sweep

        return sweep(rest)
    if rest:
        parser().error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        if args.group == "plot":
            return plot(args)
        if (args.group, getattr(args, "verb", None)) == ("bag", "info"):
            return bag_info(args)
        join_domain(args)
        import rclpy

        if args.group == "view":
            return view(args)
        if (args.group, args.verb) == ("bag", "record"):
            return bag_record(args)
        from rclpy.executors import ExternalShutdownException

        try:  # rclpy's handlers take a stop signal from here on (a pending one at once)
            rclpy.init()
            node = rclpy.create_node("choirbot_cli", start_parameter_services=False)
            rclpy.get_global_executor()  # what the verbs spin the node in
        finally:
            _take_stop_signals()
        try:
            return VERBS[(args.group, args.verb)](node, args)
        except ExternalShutdownException:  # SIGTERM: rclpy shut the context down; the same as Ctrl-C
            return 0
        except Exception:
            if not rclpy.ok():  # SIGTERM between two spins: the next one fails on the shut-down context
                return 0
            raise
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    except ChoirbotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


#: The signals that stop a tool (rclpy's handlers take them once ROS is up).
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}

#: The verbs that query the graph through a node of the command's own, by (group, verb).
VERBS = {
    ("topic", "list"): topic_list,
    ("topic", "info"): topic_info,
    ("topic", "echo"): topic_echo,
    ("topic", "hz"): topic_rate,
    ("topic", "bw"): topic_rate,
    ("node", "list"): node_list,
    ("param", "list"): param_list,
    ("param", "get"): param_get,
}

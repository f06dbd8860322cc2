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
import sys
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import yaml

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
    args, rest = parser().parse_known_args(argv)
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

        rclpy.init()
        node = rclpy.create_node("choirbot_cli", start_parameter_services=False)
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


def view(args: argparse.Namespace) -> int:
    """The window of ``--gui`` (:mod:`choirbot.viz.gui`), joined to a run already going."""
    from choirbot.viz.gui import main as window

    if not os.environ.get("DISPLAY"):
        raise ChoirbotError("the window needs a display, and DISPLAY is not set (a desktop, or xvfb-run -a ...)")
    robot = args.robot
    if robot is None and args.run is not None and (args.run / "scenario.yaml").exists():
        robot = yaml.safe_load((args.run / "scenario.yaml").read_text()).get("robot")
    return window(["--ros-args", "-p", f"robot:={robot or 'turtlebot3_burger'}"])


def plot(args: argparse.Namespace) -> int:
    from choirbot.runner.results import read_bag, read_run
    from choirbot.viz.plots import plot_comparison, plot_run

    def read(path: Path):
        return read_bag(path, args.scenario) if path.suffix == ".mcap" else read_run(path)

    if len(args.run) > 1:
        if args.out is None or args.out.suffix != ".png":
            raise ChoirbotError("comparing runs writes one PNG: give it with --out FILE.png")
        runs = {}
        for path in args.run:
            run = read(path)
            safety = "off" if run.scenario.safety is None else f"on, {run.scenario.safety.distance_m:g} m"
            runs[f"{path.name} (safety {safety})"] = run
        print(plot_comparison(runs, args.out))
        return 0
    (path,) = args.run
    out = args.out or (path.parent if path.suffix == ".mcap" else path)
    out.mkdir(parents=True, exist_ok=True)
    for written in plot_run(out, read(path)):
        print(written)
    return 0


def bag_record(args: argparse.Namespace) -> int:
    """Record until Ctrl-C or SIGTERM, then take what is still queued (a recorder may
    run behind a fast run) and close the file with its summary and index."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from choirbot.ros.bag import BagRecorder
    from choirbot.ros.spin import init_with_stop_signals

    if not args.all and not args.topics:
        raise ChoirbotError("give the topics to record, or -a for all of them")
    stop = init_with_stop_signals()
    recorder = BagRecorder(args.output, [] if args.all else args.topics, use_sim_time=args.use_sim_time)
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    try:
        while not stop:
            executor.spin_once(timeout_sec=0.1)
        quiet_since = time.monotonic()
        while time.monotonic() - quiet_since < DRAIN_QUIET_SEC and len(stop) < 2:  # a second signal: now
            taken = sum(recorder.counts.values())
            executor.spin_once(timeout_sec=0.05)
            if sum(recorder.counts.values()) != taken:
                quiet_since = time.monotonic()
    finally:
        recorder.close()
        executor.shutdown(timeout_sec=0)
        recorder.destroy_node()
        rclpy.try_shutdown()
    print(f"recorded {sum(recorder.counts.values())} messages on {len(recorder.counts)} topics to {args.output}")
    return 0


#: After the stop signal, the recorder takes queued messages until none came for this long.
DRAIN_QUIET_SEC = 0.5


def bag_info(args: argparse.Namespace) -> int:
    from choirbot.ros.bag import bag_summary

    info = bag_summary(args.bag_file)
    print(f"Files:             {args.bag_file}\nStorage id:        mcap\nDuration:          {info['duration_s']:.3f}s")
    print(f"Messages:          {info['messages']}\nTopic information:")
    for topic, t in info["topics"].items():
        print(f"  Topic: {topic} | Type: {t['type']} | Count: {t['count']} | Serialization Format: cdr")
    return 0


#: Discovery goes on after ``--spin-time`` until another node has been seen (at most
#: :data:`FIRST_CONTACT_SEC`: a late joiner may hear the others only at their next
#: announcement) and the graph has not changed for :data:`DISCOVERY_SETTLE_SEC` (wall
#: seconds), at most :data:`DISCOVERY_MAX_SEC` more: a graph of many endpoints arrives
#: over seconds, and an endpoint's node name after the endpoint.
FIRST_CONTACT_SEC, DISCOVERY_SETTLE_SEC, DISCOVERY_MAX_SEC = 5.0, 1.0, 10.0
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"


def discover(node, args: argparse.Namespace) -> None:
    """Let discovery run for ``--spin-time`` seconds, as ros2cli's daemon-less mode
    does, then on until the graph stops changing (bounded)."""
    import rclpy

    start = time.monotonic()
    snapshot, changed = None, start
    while True:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        seen = _graph(node)
        if seen != snapshot:
            snapshot, changed = seen, now
        contact = len(seen[1]) > 1 or now - start >= FIRST_CONTACT_SEC  # a node besides this one
        done = now - start >= args.spin_time and contact and now - changed >= DISCOVERY_SETTLE_SEC
        if done or now - start >= args.spin_time + DISCOVERY_MAX_SEC:
            return


def _graph(node) -> tuple:
    """What the tools show of the graph: topics and their types, and nodes."""
    topics = sorted((name, tuple(types)) for name, types in node.get_topic_names_and_types())
    nodes = sorted(node.get_node_names_and_namespaces())
    return topics, nodes


def topic_list(node, args: argparse.Namespace) -> int:
    discover(node, args)
    for name, types in sorted(node.get_topic_names_and_types()):
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def wait_for_type(node, args: argparse.Namespace) -> str:
    """The topic's type, once discovery has seen it (a late joiner may need a few seconds)."""
    from choirbot.ros.introspection import IntrospectionError, topic_type

    discover(node, args)
    deadline = time.monotonic() + max(args.spin_time, 5.0)
    while True:
        try:
            return topic_type(node, args.topic)
        except IntrospectionError:
            if time.monotonic() > deadline:
                raise
            discover(node, argparse.Namespace(spin_time=0.2))


def topic_info(node, args: argparse.Namespace) -> int:
    import rclpy

    print(f"Type: {wait_for_type(node, args)}\n")

    def endpoints() -> tuple[list, list]:
        return node.get_publishers_info_by_topic(args.topic), node.get_subscriptions_info_by_topic(args.topic)

    deadline = time.monotonic() + DISCOVERY_MAX_SEC  # an endpoint's node name comes after the endpoint
    while any(i.node_name == UNKNOWN_NODE for infos in endpoints() for i in infos) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    for kind, infos in zip(("Publisher", "Subscription"), endpoints(), strict=True):
        print(f"{kind} count: {len(infos)}")
        for info in infos if args.verbose else []:
            qos = info.qos_profile
            print(f"\nNode name: {info.node_name}\nNode namespace: {info.node_namespace}")
            print(f"Topic type: {info.topic_type}\nEndpoint type: {info.endpoint_type.name}")
            print(f"QoS profile:\n  Reliability: {qos.reliability.name}\n  History (Depth): {qos.history.name} "
                  f"({qos.depth})\n  Durability: {qos.durability.name}")  # fmt: skip
        print()
    return 0


def subscribe(node, args: argparse.Namespace, callback: Callable, *, raw: bool) -> type:
    """Subscribe to ``args.topic`` with the publishers' QoS; wait for the topic to appear."""
    from choirbot.ros.introspection import matching_qos, message_class

    cls = message_class(getattr(args, "type", None) or wait_for_type(node, args))
    node.create_subscription(cls, args.topic, callback, matching_qos(node, args.topic), raw=raw)
    return cls


def topic_echo(node, args: argparse.Namespace) -> int:
    import rclpy

    from choirbot.ros.introspection import message_to_data

    received: list = []

    def on_message(msg) -> None:
        print(yaml.safe_dump(message_to_data(msg), sort_keys=False, default_flow_style=False), end="")
        print("---", flush=True)
        received.append(1)

    subscribe(node, args, on_message, raw=False)
    while rclpy.ok() and not (args.once and received):
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def topic_rate(node, args: argparse.Namespace) -> int:
    """``hz`` and ``bw``: a report a second over a sliding window of arrivals."""
    import rclpy
    from rclpy.parameter import Parameter

    from choirbot.ros.introspection import IntrospectionError, bandwidth_stats, human_bytes, rate_stats

    if args.use_sim_time:
        node.set_parameters([Parameter("use_sim_time", value=True)])
    stamps: deque[float] = deque(maxlen=args.window)
    sizes: deque[int] = deque(maxlen=args.window)

    def on_message(raw: bytes) -> None:
        stamps.append(node.get_clock().now().nanoseconds * 1e-9)
        sizes.append(len(raw))

    subscribe(node, args, on_message, raw=True)
    reports, next_report = 0, time.monotonic() + 1.0
    while rclpy.ok() and (args.max_reports is None or reports < args.max_reports):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() < next_report:
            continue
        next_report += 1.0
        try:
            if args.verb == "hz":
                s = rate_stats(stamps)
                print(f"average rate: {s['rate']:.3f}\n\tmin: {s['min']:.3f}s max: {s['max']:.3f}s "
                      f"std dev: {s['std_dev']:.5f}s window: {s['window'] + 1}", flush=True)  # fmt: skip
            else:
                s = bandwidth_stats(stamps, sizes)
                print(f"{human_bytes(s['bytes_per_sec'])}/s from {s['window']} messages\n\tMessage size mean: "
                      f"{human_bytes(s['mean'])} min: {human_bytes(s['min'])} max: {human_bytes(s['max'])}",
                      flush=True)  # fmt: skip
            reports += 1
        except IntrospectionError:
            continue  # not enough messages yet
    return 0


def node_list(node, args: argparse.Namespace) -> int:
    discover(node, args)
    names = {f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()}
    for name in sorted(names - {"/choirbot_cli"}):
        print(name)
    return 0


def _parameter_call(node, args: argparse.Namespace, call: Callable):
    """``call(client)``'s future's result, from ``args.node_name``'s parameter services."""
    import rclpy
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, args.node_name)
    if not client.wait_for_services(timeout_sec=max(args.spin_time, 5.0)):
        raise ChoirbotError(f"node {args.node_name} has no parameter services (no such node, or started without)")
    future = call(client)
    rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
    if not future.done():
        raise ChoirbotError(f"node {args.node_name} did not answer within 10 s")
    return future.result()


def param_list(node, args: argparse.Namespace) -> int:
    """As ``ros2 param list NODE``."""
    for name in sorted(_parameter_call(node, args, lambda c: c.list_parameters()).result.names):
        print(f"  {name}")
    return 0


def param_get(node, args: argparse.Namespace) -> int:
    """As ``ros2 param get NODE NAME``."""
    from rclpy.parameter import Parameter, parameter_value_to_python

    (value,) = _parameter_call(node, args, lambda c: c.get_parameters([args.parameter_name])).values
    kind = Parameter.Type(value.type)
    if kind is Parameter.Type.NOT_SET:
        print(f"Parameter not set: {args.parameter_name}")
        return 1
    python = parameter_value_to_python(value)
    if kind.name.endswith("_ARRAY"):
        print(f"{kind.name[:-6].capitalize()} values are: {list(python)}")
    else:
        print(f"{kind.name.capitalize()} value is: {python}")
    return 0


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

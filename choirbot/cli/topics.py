"""``choirbot topic list/info/echo/hz/bw``, as ``ros2 topic``'s, and the discovery of the
graph they (and ``choirbot node list``) wait for first."""

from __future__ import annotations

import argparse
import time
from collections import deque
from collections.abc import Callable

import yaml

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

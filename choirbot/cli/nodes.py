"""``choirbot node list`` and ``choirbot param list/get``, as ``ros2 node`` and ``ros2 param``'s."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from choirbot.cli.topics import discover
from choirbot.errors import ChoirbotError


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

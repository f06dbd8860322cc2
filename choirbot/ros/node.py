"""The base of the toolbox's nodes: an rclpy Node with a smaller wait set.

rclpy gives every publisher and subscription two QoS-event handlers (incompatible QoS,
incompatible type) that join the executor's wait set, which rclpy rebuilds on every
wake-up: in a lockstep run that rebuilding, not the control law, was what limited the
speed (``scripts/bench_formation.py``). The toolbox's nodes create theirs without
them; ``choirbot topic info -v`` still shows every endpoint's QoS profile. They also
start no parameter services (six per node, and the type-description service): their
parameters are read once at start, and each run writes them to ``params.yaml``, so
``ros2 param`` does not reach these nodes.
"""

from __future__ import annotations

from typing import Any

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter


class LeanNode(Node):
    """:class:`rclpy.node.Node` whose publishers and subscriptions (rclpy's own
    /parameter_events and /clock included) have no default event handlers unless asked."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("start_parameter_services", False)
        overrides = list(kwargs.get("parameter_overrides") or [])
        overrides.append(Parameter("start_type_description_service", value=False))
        kwargs["parameter_overrides"] = overrides
        super().__init__(*args, **kwargs)

    def create_publisher(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("event_callbacks", SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)

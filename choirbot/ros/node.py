"""The base of the toolbox's nodes: an rclpy Node with a smaller wait set.

rclpy gives every publisher and subscription two QoS-event handlers (incompatible QoS,
incompatible type) that join the executor's wait set, which rclpy rebuilds on every
wake-up: in a lockstep run that rebuilding, not the control law, was what limited the
speed (``scripts/bench_formation.py``). The toolbox's nodes create theirs without
them; ``choirbot topic info -v`` still shows every endpoint's QoS profile. They start
rclpy's parameter services, so ``ros2 param`` (and ``choirbot param``) list and read
their parameters. In every wake-up's wait set they cost the flagship 3-6 % of its speed;
the lean executor waits for them every 50 ms, and then they cost nothing measurable
(``scripts/bench_formation.py --parameter-services``). With
``CHOIRBOT_PARAMETER_SERVICES=0`` in the environment they start none, as the runner
does for teams of more than 24 robots: each node's six services are twelve more DDS
endpoints to create and discover, and they doubled a 100-robot team's start-up. With
``CHOIRBOT_ROSOUT=0`` they log to their process's console (the run's ``logs/``) but not
to ``/rosout``, as the runner does for such teams too: a node's ``/rosout`` publisher
is one more endpoint (2,500 nodes made in one process: 2.7 s with theirs, 1.7 s
without; a 2,000-robot run started in 16.6-18.1 s with them, 12.5-16.2 s without). The
type-description service (Jazzy's, for tools that fetch message definitions) is off.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, ClassVar

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter

if TYPE_CHECKING:
    from choirbot.ros.group_commands import CommandBatch

#: Set to 0, the toolbox's nodes start without parameter services (see the module docstring).
PARAMETER_SERVICES_VARIABLE = "CHOIRBOT_PARAMETER_SERVICES"
#: Set to 0, they log to their process's console alone, not to ``/rosout`` too.
ROSOUT_VARIABLE = "CHOIRBOT_ROSOUT"


class LeanNode(Node):
    """:class:`rclpy.node.Node` whose publishers and subscriptions (rclpy's own
    /parameter_events and /clock included) have no default event handlers unless asked.

    ``command_batch``: the node is the last stage of an agent of a batched group, and
    its robot's commands go with the group's (:class:`choirbot.ros.group_commands.CommandBatch`,
    which its :class:`~choirbot.ros.signed.CommandPublisher` takes); None otherwise."""

    #: The ROS parameters this class's own ``__init__`` declares (LeanNode: rclpy's). A
    #: guidance or controller class (what a law subclasses) that declares more lists them
    #: in its own, so that a law's parameters are checked against its node's before any
    #: node exists (:meth:`declared_parameters`); tests/test_nodes.py holds each list to
    #: what a real node declares.
    ros_parameters: ClassVar[tuple[str, ...]] = ("use_sim_time", "start_type_description_service")

    @classmethod
    def declared_parameters(cls) -> frozenset[str]:
        """Every ROS parameter a node of this class declares but its law's (and rclpy's
        ``qos_overrides.*``, which no law's name can be): its own class's and its bases'."""
        return frozenset(name for klass in cls.__mro__ for name in vars(klass).get("ros_parameters", ()))

    def __init__(self, *args: Any, command_batch: CommandBatch | None = None, **kwargs: Any) -> None:
        self.command_batch = command_batch
        kwargs.setdefault("start_parameter_services", os.environ.get(PARAMETER_SERVICES_VARIABLE, "1") != "0")
        kwargs.setdefault("enable_rosout", os.environ.get(ROSOUT_VARIABLE, "1") != "0")
        overrides = list(kwargs.get("parameter_overrides") or [])
        overrides.append(Parameter("start_type_description_service", value=False))
        kwargs["parameter_overrides"] = overrides
        super().__init__(*args, **kwargs)
        self._reported = False

    def report(self) -> None:
        """Log what the node counted (messages published, and so on), for the runner's
        results: nothing by default. Called once, as the node stops."""

    def report_once(self) -> None:
        """:meth:`report`, unless done: as the node is destroyed, or before (a process
        reports every node before it destroys any: a big team's take seconds)."""
        if not getattr(self, "_reported", True):
            self._reported = True
            self.report()

    def destroy_node(self) -> None:
        self.report_once()
        super().destroy_node()

    def create_publisher(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("event_callbacks", PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("event_callbacks", SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)

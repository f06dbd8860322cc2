"""Base guidance node: who this agent is, who its neighbours are, where it is."""

from __future__ import annotations

from typing import Any, ClassVar

from rclpy.parameter import Parameter

from choirbot.communicator import NEIGHBOR_WIRE, Communicator, Wire
from choirbot.errors import ParameterError
from choirbot.ros.local_exchange import LocalExchange
from choirbot.ros.node import LeanNode
from choirbot.ros.params import declare
from choirbot.ros.pose import POSE_PARAMETERS, Pose, subscribe_pose


class Guidance(LeanNode):
    """Base ROS node of the guidance level (extend it, do not instantiate it).

    ROS parameters (read-only): ``agent_id`` (int, 0..N-1), ``N`` (int, team size),
    ``in_neigh`` and ``out_neigh`` (lists of agent ids); ``lockstep`` (bool, default
    false: compute on each simulator step's data rather than on a timer).

    Attributes: ``agent_id``, ``n_agents``, ``in_neighbors``, ``out_neighbors``,
    ``current_pose`` (:class:`~choirbot.Pose`), ``communicator``.

    :param pos_handler: the default pose source, which ROS parameter ``pose_source``
        overrides (see :func:`~choirbot.ros.pose.subscribe_pose`); None for no pose
        subscription.
    :param pos_topic: the odometry topic, relative to the agent's namespace.
    :param exchange: the agents of this process whose neighbour data come in memory
        (the ``groups`` layout: :mod:`choirbot.ros.local_exchange`); None: over DDS.
    :param node_kwargs: passed to :class:`rclpy.node.Node` (namespace,
        parameter_overrides, context...), so several agents can share a process.
    """

    #: What the agents exchange (see :class:`~choirbot.communicator.Wire`).
    wire: ClassVar[Wire] = NEIGHBOR_WIRE
    ros_parameters = ("agent_id", "N", "in_neigh", "out_neigh", "lockstep", *POSE_PARAMETERS)

    def __init__(self, pos_handler: str | None = None, pos_topic: str | None = None, *,
                 exchange: LocalExchange | None = None, **node_kwargs: Any) -> None:  # fmt: skip
        super().__init__("guidance", **node_kwargs)
        self.agent_id: int = declare(self, "agent_id", Parameter.Type.INTEGER, "id of this agent", read_only=True)
        self.n_agents: int = declare(self, "N", Parameter.Type.INTEGER, "number of agents", read_only=True)
        self.in_neighbors: list[int] = list(
            declare(self, "in_neigh", Parameter.Type.INTEGER_ARRAY, "ids this agent hears", read_only=True)
        )
        self.out_neighbors: list[int] = list(
            declare(self, "out_neigh", Parameter.Type.INTEGER_ARRAY, "ids this agent sends to", read_only=True)
        )
        self.lockstep: bool = declare(self, "lockstep", False, "compute on each simulator step's odometry")
        self._check_ids()
        #: The agents of this process that exchange in memory (None: none do).
        self.exchange = exchange
        self.current_pose = Pose()
        if pos_handler is not None:
            states = None if exchange is None else exchange.states  # a group's robots' states come together
            self.subscription = subscribe_pose(self, self.current_pose, pos_handler, pos_topic, callback=self.on_pose,
                                               states=states)  # fmt: skip
        # Never blocking: one executor carries the agent's nodes, and nothing waits in a callback.
        self.communicator = Communicator(self, self.agent_id, self.in_neighbors, wire=self.wire, blocking=False,
                                         local=exchange, out_neighbors=self.out_neighbors)  # fmt: skip

    def on_pose(self) -> None:
        """Called after each new pose; subclasses that compute on data rather than on a
        timer override it."""

    def destroy_node(self) -> None:
        self.report_once()  # while the communicator's counts are there
        if getattr(self, "communicator", None) is not None:
            self.communicator.destroy()
            self.communicator = None
        super().destroy_node()

    def _check_ids(self) -> None:
        name = self.get_fully_qualified_name()
        if self.n_agents < 1:
            raise ParameterError(f"{name}: parameter 'N' must be at least 1, got {self.n_agents}")
        if not 0 <= self.agent_id < self.n_agents:
            raise ParameterError(f"{name}: parameter 'agent_id' must be in 0..{self.n_agents - 1}, got {self.agent_id}")
        for field in ("in_neigh", "out_neigh"):
            ids = self.in_neighbors if field == "in_neigh" else self.out_neighbors
            for j in ids:
                if not 0 <= j < self.n_agents or j == self.agent_id:
                    raise ParameterError(
                        f"{name}: parameter '{field}' holds {j}, which is not another agent's id "
                        f"(0..{self.n_agents - 1}, not {self.agent_id})"
                    )
            if len(set(ids)) != len(ids):
                raise ParameterError(f"{name}: parameter '{field}' lists an agent twice: {ids}")

"""Synchronous data exchange with graph neighbours over typed ROS 2 messages.

Each agent publishes on ``/<its namespace>/communicator`` and subscribes to its
in-neighbours' topics. A round is tagged with a number that every agent derives from
the shared clock, so agents started at different times still agree on it. The wait
for a round is bounded; data are validated before they reach the caller.

Two ways to wait: :meth:`Communicator.neighbors_exchange` blocks (ChoiRbot's API: a
private node is spun meanwhile), or, with ``blocking=False``, the owner sends with
:meth:`~Communicator.neighbors_send`, hears of each arrival through ``on_receive`` and
collects the round with :meth:`~Communicator.round_result`, so that one executor (of
any kind) can carry many agents without nesting.
"""

from __future__ import annotations

import struct
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar, overload

import numpy as np
from choirbot_interfaces.msg import NeighborData, OptimizationData
from rclpy.node import Node

from choirbot.core.auth import MALFORMED, SequenceNumbers, TopicMac, Verifier, sign, team_key
from choirbot.core.exchange_rounds import ExchangeMessage, ExchangeRounds
from choirbot.core.naming import agent_namespace
from choirbot.ros.cdr import (
    neighbor_data_bytes,
    optimization_data_bytes,
    read_neighbor_data,
    read_optimization_data,
)
from choirbot.ros.executor import LeanExecutor
from choirbot.ros.local_exchange import LocalExchange, Parcel
from choirbot.ros.node import LeanNode
from choirbot.ros.qos import OVERRIDABLE, TEAM_QOS, Liveliness, publish_counted

#: The neighbour exchange's QoS: the team's (:data:`choirbot.ros.qos.TEAM_QOS`), so
#: that a neighbour matched late still gets the rounds it missed.
QOS = TEAM_QOS

#: Neighbour data more than this many seconds of rounds ahead of the agent's own round
#: is dropped (owners set :attr:`Communicator.max_round_lead` from it; see
#: :attr:`ExchangeRounds.max_round_lead`).
MAX_ROUND_LEAD_SEC = 5.0
#: Why a message that passed its tag (or came without a key) was dropped: its content
#: did not fit (see :meth:`ExchangeRounds.problem`).
INVALID = "invalid"


@dataclass(frozen=True)
class Wire:
    """What an exchange sends: the message type, its topic's name in the sender's
    namespace, and its serialized form both ways, ``pack(sender, recipient, round,
    stamp_ns, shape, payload, header, sequence)`` (its tag zero) and ``read(bytes) ->
    ExchangeMessage``."""

    msg_type: type
    name: str
    pack: Callable[..., bytes]
    read: Callable[[bytes], ExchangeMessage]

    def topic(self, sender: int) -> str:
        """Where agent ``sender`` publishes it: ``/agent_j/<name>``."""
        return f"/{agent_namespace(sender)}/{self.name}"


def _pack_neighbor(sender, recipient, round_number, stamp_ns, shape, payload, header, sequence) -> bytes:
    return neighbor_data_bytes(sender, recipient, round_number, stamp_ns, shape, payload, sequence)


def _pack_optimization(sender, recipient, round_number, stamp_ns, shape, payload, header, sequence) -> bytes:
    if recipient != -1:
        raise ValueError("an OptimizationData goes to every out-neighbour: it has no recipient")
    solve, newest, start = header
    return optimization_data_bytes(sender, solve, start, round_number, newest, stamp_ns, shape, payload, sequence)


def _read_optimization(data: bytes) -> ExchangeMessage:
    sender, solve, start, round_number, newest, shape, payload = read_optimization_data(data)
    return ExchangeMessage(sender, -1, round_number, shape, payload, (solve, newest, start))


#: NeighborData on ``/agent_j/communicator``: a distributed-control law's states.
NEIGHBOR_WIRE = Wire(
    NeighborData, "communicator", _pack_neighbor, lambda data: ExchangeMessage(*read_neighbor_data(data))
)
#: OptimizationData on ``/agent_j/optimization``: the rounds of a distributed solve; its
#: header is (the solve the payload is a round of, the newest solve the sender knows, the
#: round that one begins at) (see :mod:`choirbot.guidance.optimization`).
OPTIMIZATION_WIRE = Wire(OptimizationData, "optimization", _pack_optimization, _read_optimization)


T = TypeVar("T")


class _OfRounds(Generic[T]):
    """An attribute of a communicator's :class:`ExchangeRounds`, read and set on the
    communicator: its owner configures the exchange and reads its state there."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, communicator: None, owner: type) -> _OfRounds[T]: ...
    @overload
    def __get__(self, communicator: Communicator, owner: type) -> T: ...
    def __get__(self, communicator: Communicator | None, owner: type) -> T | _OfRounds[T]:
        return self if communicator is None else getattr(communicator._rounds, self.name)

    def __set__(self, communicator: Communicator, value: T) -> None:
        setattr(communicator._rounds, self.name, value)


class Communicator:
    """Neighbour exchange for one agent, owned by (and named after) its guidance node.

    Blocking, it uses a private node ``communicator`` in the guidance's namespace, spun
    only while a round waits, so the guidance's own executor never re-enters itself.
    Non-blocking, its subscriptions belong to the owner node and are spun with it.

    :param node: the owning node (its context, namespace and clock are used).
    :param agent_id: this agent's id.
    :param in_neighbors: agents whose data this one receives.
    :param timeout_sec: longest wall-clock wait for one round.
    :param wire: what is sent (:data:`NEIGHBOR_WIRE`, :data:`OPTIMIZATION_WIRE`).
    :param blocking: whether :meth:`neighbors_exchange` waits (see the module docstring).
    :param local: the agents hosted in this process whose data come in memory, not
        over DDS (:mod:`choirbot.ros.local_exchange`: the ``groups`` layout); None: all over DDS.
    :param out_neighbors: who hears this agent; with ``local``, its data go on DDS only
        if one of them is in another process or it is shown
        (:meth:`~choirbot.ros.local_exchange.LocalExchange.on_dds`); None: always.
    """

    # The exchange's settings and state, kept by its ExchangeRounds (what each means: there).
    expected_shape: _OfRounds[tuple[int, ...] | None] = _OfRounds()
    payload_problem: _OfRounds[Callable[[np.ndarray], str] | None] = _OfRounds()
    max_round_lead: _OfRounds[int | None] = _OfRounds()
    round_lag: _OfRounds[int] = _OfRounds()
    missing: _OfRounds[set[int]] = _OfRounds()
    heard: _OfRounds[set[int]] = _OfRounds()

    def __init__(
        self,
        node: Node,
        agent_id: int,
        in_neighbors: Sequence[int],
        *,
        timeout_sec: float = 0.5,
        wire: Wire = NEIGHBOR_WIRE,
        blocking: bool = True,
        local: LocalExchange | None = None,
        out_neighbors: Sequence[int] | None = None,
    ) -> None:
        self.agent_id = agent_id
        self.timeout_sec = timeout_sec
        self.wire = wire
        self._rounds = ExchangeRounds()
        #: The team's key (None: a run without one, nothing signed or checked; docs/faults.md).
        key = team_key()
        self._topic = wire.topic(agent_id)
        self._mac = None if key is None else TopicMac(key, self._topic)
        self._sequence = SequenceNumbers()
        # Authenticated where a message crosses processes: a neighbour of this process
        # (``local``) hands its data over in memory, where nobody else can put any.
        near = frozenset(j for j in in_neighbors if local is not None and j in local.hosted)
        self._verifiers = {} if key is None else {j: Verifier(key, wire.topic(j)) for j in in_neighbors
                                                  if j not in near}  # fmt: skip
        self.published: Counter[str] = Counter()
        self._owner = node
        #: Called after each accepted message (non-blocking use: see whether the round is complete).
        self.on_receive: Callable[[], None] | None = None
        self._node, self._executor = node, None
        if blocking:
            self._node = LeanNode(
                "communicator",
                namespace=node.get_namespace(),
                context=node.context,
                enable_rosout=False,
            )
            self._executor = LeanExecutor(context=node.context)
            self._executor.add_node(self._node)
        # The owner's node publishes (only receiving needs the private node): its QoS
        # overrides come from the owner's parameters, and its process delivers what it
        # published before going down (choirbot.ros.spin.deliver_published).
        on_dds = local is None or out_neighbors is None or local.on_dds(agent_id, out_neighbors)
        self._publisher = node.create_publisher(wire.msg_type, self._topic, QOS,
                                                qos_overriding_options=OVERRIDABLE) if on_dds else None  # fmt: skip
        # Serialized both ways (choirbot.ros.cdr): a message per agent and round.
        self._liveliness = Liveliness(self._node)
        self._local = local
        self._near = near
        self._subscriptions = {
            j: self._liveliness.subscribe(j, lambda events, j=j: self._node.create_subscription(
                wire.msg_type, wire.topic(j), lambda data, j=j: self._on_data(j, data), QOS, raw=True,
                event_callbacks=events))
            for j in in_neighbors if j not in self._near
        }  # fmt: skip
        if local is not None:
            local.join(agent_id, self._near, self._node, self._on_parcel)
        self._draining = False

    def neighbors_exchange(
        self,
        data: np.ndarray | Mapping[int, np.ndarray],
        in_neighbors: Sequence[int],
        out_neighbors: Sequence[int],
        singleton: bool = True,
        *,
        round_number: int | None = None,
    ) -> dict[int, np.ndarray]:
        """Send ``data`` to the out-neighbours and collect the in-neighbours' data.

        :param data: an array sent to every out-neighbour (``singleton=True``), or
            ``{j: array}`` with one entry per out-neighbour (``singleton=False``).
        :param round_number: this round's number, normally from the shared clock;
            defaults to one more than the last round.
        :return: ``{j: data_j}`` for each in-neighbour whose data for this round (or a
            newer one) arrived within ``timeout_sec``; missing neighbours are absent.
        """
        self.neighbors_send(data, out_neighbors, singleton, round_number=round_number)
        return self.neighbors_receive(in_neighbors)

    def neighbors_send(
        self,
        data: np.ndarray | Mapping[int, np.ndarray],
        out_neighbors: Sequence[int],
        singleton: bool = True,
        *,
        round_number: int | None = None,
        stamp_ns: int | None = None,
        header: tuple[int, ...] = (),
    ) -> None:
        """Start a round: publish its data (arguments as for :meth:`neighbors_exchange`),
        stamped ``stamp_ns`` (default: now, on the owner's clock), with the ``header``
        fields of its wire's type (an OptimizationData's solve, newest and start).

        A neighbour matched later gets it still (:data:`QOS`): no round is lost to
        discovery.
        """
        self._rounds.open(round_number)
        stamp = self._owner.get_clock().now().nanoseconds if stamp_ns is None else stamp_ns
        if singleton:
            self._publish(self._message(np.asarray(data, dtype=float), -1, stamp, header))
            return
        missing = set(out_neighbors) - set(data)
        if missing:
            raise ValueError(f"agent {self.agent_id}: no data given for out-neighbours {sorted(missing)}")
        for j in out_neighbors:
            self._publish(self._message(np.asarray(data[j], dtype=float), j, stamp, header))

    def _publish(self, msg: bytes) -> None:
        if self._publisher is not None:
            publish_counted(self._publisher, msg, self.published)
        if self._local is not None:
            self._local.send(self.agent_id, msg)

    def neighbors_receive(self, in_neighbors: Sequence[int]) -> dict[int, np.ndarray]:
        """Wait (bounded) for this round's data from ``in_neighbors``.

        Neighbours that missed the previous round (``missing``) are not waited for: what
        they sent is taken without blocking, so a lost neighbour costs one timeout, not
        one per round, and a neighbour that comes back is heard at once.
        """
        if self._executor is None:
            raise RuntimeError(f"agent {self.agent_id}: a non-blocking communicator has no neighbors_receive")
        deadline = time.monotonic() + self.timeout_sec
        while not self._rounds.complete(in_neighbors):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            self._executor.spin_once(timeout_sec=remaining)
        return self._close_round(in_neighbors)

    def gone(self, in_neighbors: Sequence[int]) -> set[int]:
        """Those of ``in_neighbors`` whose writer is not alive: not matched yet,
        destroyed, or dead (:class:`~choirbot.ros.qos.Liveliness`: one that is only
        slow is still alive)."""
        return {j for j in in_neighbors if not (self._local.alive(j) if j in self._near else self._liveliness.alive(j))}

    def unanswered(self, in_neighbors: Sequence[int]) -> set[int]:
        """Those of ``in_neighbors``, not known missing, whose data for the open round are not in."""
        return self._rounds.unanswered(in_neighbors)

    def round_result(self, in_neighbors: Sequence[int], final: bool) -> dict[int, np.ndarray] | None:
        """Non-blocking counterpart of :meth:`neighbors_receive`: the round's data once
        every neighbour not known missing has sent it, else None; with ``final`` (the
        owner's wait ran out) whatever arrived."""
        if not final and not self._rounds.complete(in_neighbors):
            return None
        return self._close_round(in_neighbors)

    def _close_round(self, in_neighbors: Sequence[int]) -> dict[int, np.ndarray]:
        self._drain([j for j in in_neighbors if not self._rounds.fresh(j)])
        return self._rounds.close(in_neighbors)

    def _drain(self, neighbors: Sequence[int]) -> None:
        """Take every message already queued from ``neighbors``, before the round closes
        without their data: a neighbour whose data wait behind junk (executors take one
        message per subscription and wake-up) is late, not absent."""
        if not neighbors:  # a round complete: nothing to take (its usual close)
            return
        self._draining = True  # the round is being closed: on_receive must not close it too
        try:
            if self._local is not None:
                self._local.take(self.agent_id, self._near.intersection(neighbors))
            for j in neighbors:
                if j in self._near:
                    continue
                sub = self._subscriptions[j]
                with sub.handle:
                    for _ in range(QOS.depth):  # the most a subscription holds
                        taken = sub.handle.take_message(sub.msg_type, sub.raw)
                        if taken is None:
                            break
                        self._on_data(j, taken[0])
        finally:
            self._draining = False

    @property
    def subscriber_count(self) -> int:
        """How many agents currently subscribe to this agent's data (for readiness checks)."""
        return 0 if self._publisher is None else self._publisher.get_subscription_count()

    def destroy(self) -> None:
        if self._local is not None:
            self._local.leave(self.agent_id)
        if self._executor is not None:
            self._executor.remove_node(self._node)
            self._executor.shutdown(timeout_sec=0)
            self._node.destroy_node()

    def _message(self, array: np.ndarray, recipient: int, stamp_ns: int, header: tuple[int, ...]) -> bytes:
        """A message of the wire's type, serialized, and signed with the team's key if it
        goes on DDS (one that stays in its process is not checked: see ``_verifiers``)."""
        shape, payload = array.shape, array.ravel().tolist()
        sequence = 0 if self._mac is None else self._sequence.take()
        data = self.wire.pack(
            self.agent_id, recipient, max(self._rounds.round, 0), stamp_ns, shape, payload, header, sequence
        )
        return data if self._publisher is None else sign(self._mac, data)

    def header(self, j: int) -> tuple[int, ...]:
        """The header fields of neighbour ``j``'s latest accepted message (see :class:`Wire`)."""
        return self._rounds.header(j)

    def _on_data(self, j: int, data: bytes) -> None:
        """A message on neighbour ``j``'s topic, over DDS."""
        verifier = self._verifiers.get(j)
        if verifier is not None:  # first: a message not from the team costs its tag's check, no more
            why = verifier.check(data)
            if why:
                self._reject(j, why, why)
                return
        self._on_message(j, lambda: self.wire.read(data))

    def _on_parcel(self, j: int, parcel: Parcel) -> None:
        """A message of neighbour ``j``'s, in memory (the agents of one process: its
        bytes read once for all of them)."""
        self._on_message(j, lambda: parcel.read(self.wire.read))

    def _on_message(self, j: int, read: Callable[[], ExchangeMessage]) -> None:
        try:
            msg = read()
        except struct.error:  # lengths that run past its end
            self._reject(j, MALFORMED, "malformed: its lengths run past its end")
            return
        if msg.recipient not in (-1, self.agent_id):
            return  # meant for another out-neighbour of j
        problem = self._rounds.problem(j, msg)
        if problem:
            self._reject(j, INVALID, problem)
            return
        if self._rounds.take(j, msg) and self.on_receive is not None and not self._draining:
            self.on_receive()

    @property
    def rejected(self) -> int:
        """Messages dropped, in all."""
        return self._rounds.rejected

    def _reject(self, j: int, reason: str, problem: str) -> None:
        self._rounds.reject(j, reason)
        self._owner.get_logger().warning(
            f"dropped data on {self.wire.topic(j)}: {problem} ({self.rejected} dropped so far)",
            throttle_duration_sec=5.0,
        )

    def rejection_counts(self) -> dict[str, dict[str, int]]:
        """What was dropped, by in-neighbour and reason: ``{"agent_2": {"forged or altered": 40}}``."""
        return self._rounds.rejection_counts()

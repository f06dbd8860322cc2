"""Neighbour data between agents of one process, in memory: the ``groups`` layout's
exchange inside a group.

Each message is the one the sender would publish (serialized; signed under the team's
key if it goes on DDS too), handed to each in-neighbour hosted in the process through
a guard condition of the receiver's node: taken in a callback of the receiver's
executor, in the order sent, read once for all of them (:class:`Parcel`) and checked
as if it had come over DDS (:meth:`choirbot.communicator.Communicator`'s
``_on_parcel``). Rounds, waits and timeouts are the same; only the transport is a call,
and no DDS endpoint is made for it. A neighbour in another process is heard over DDS
as in every layout. An agent whose communicator is destroyed (its nodes, by a fault)
has gone: its neighbours hold, as when a process dies.

The agents' timers share one: each agent's wait is checked on the exchange's own
node's timer (:meth:`LocalExchange.every`), not on a timer of its own. A process of
hundreds of agents woke for each of theirs, ten times a second each, and every wake
costs a look at every entity of the process (the executor's wait set). The same node
sends the group's robots' commands and takes their states, when they go together
(:mod:`choirbot.ros.group_commands`, :mod:`choirbot.ros.group_states`).
"""

from __future__ import annotations

import os
from collections import Counter, deque
from collections.abc import Callable, Collection, Hashable, Iterable
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.timer import Timer

from choirbot.ros.figures import GROUP_BUSY
from choirbot.ros.group_commands import FLUSH_SEC, GroupCommands
from choirbot.ros.group_states import GroupStates
from choirbot.ros.node import LeanNode
from choirbot.ros.spin import log_counts, log_published


class GroupNode(LeanNode):
    """The exchange's node: the shared timer and, batched, the group's commands and
    states, and how busy the group was as it stepped (by its states' topic)."""

    def __init__(self, states: GroupStates | None = None, **node_kwargs) -> None:
        super().__init__(f"local_exchange_{os.getpid()}", start_parameter_services=False, enable_rosout=False,
                         **node_kwargs)  # fmt: skip
        self.published: Counter[str] = Counter()
        self.states = states

    def report(self) -> None:
        log_published(self, self.published)
        busy = None if self.states is None else self.states.busy()
        if busy is not None:
            log_counts(self, GROUP_BUSY, {self.states.topic: busy})


class Parcel:
    """A message on its way to the hosted agents that hear its sender: its bytes, and
    what they read of them, read once for all of them (each read it anew, six times a
    message in a grid's team)."""

    __slots__ = ("_read", "data")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self._read: Any = None

    def read(self, reader: Callable[[bytes], Any]) -> Any:
        """``reader(data)``, the first time (every hearer's reader is its wire's: the same)."""
        if self._read is None:
            self._read = reader(self.data)
        return self._read


class LocalExchange:
    """The agents ``hosted`` in this process, and the messages on their way between
    them; with ``commands`` and ``states``, their robots' commands and states too.
    ``shown``: the agents whose data go on DDS even when no agent of another process
    hears them (a large team's exposed few; None: every agent's)."""

    def __init__(self, hosted: Iterable[int], commands: GroupCommands | None = None,
                 states: GroupStates | None = None, shown: Iterable[int] | None = None) -> None:  # fmt: skip
        self.hosted = frozenset(hosted)
        self.shown = None if shown is None else frozenset(shown)
        self.commands, self.states = commands, states
        self._receivers: dict[int, tuple[Callable[[int, bytes], None], deque, object]] = {}
        self._hearers: dict[int, list[int]] = {}  # by sender: the hosted agents that hear it
        self._triggered: set[int] = set()  # receivers whose guard is triggered, not yet taken
        self._node: Node | None = None  # the exchange's own (:meth:`node`)
        self._ticks: dict[Hashable, Callable[[], None]] = {}  # by agent: what it checks on the shared timer
        self._timer: Timer | None = None
        self._period = float("inf")

    def node(self, **node_kwargs) -> Node:
        """The exchange's own node, made once, before its agents' (a factory for
        :func:`choirbot.ros.spin.run_nodes`): its timer is theirs (:meth:`every`), and
        it sends the group's commands and takes its states."""
        self._node = GroupNode(self.states, **node_kwargs)
        if self.commands is not None:
            self.commands.attach(self._node, self._node.published)
            self.every("commands", FLUSH_SEC, self.commands.tick)
        if self.states is not None:
            self.states.attach(self._node)
        return self._node

    def every(self, key: Hashable, period: float, check: Callable[[], None]) -> None:
        """Call ``check`` at least every ``period`` wall seconds while ``key`` (an agent)
        is here, on the exchange's shared timer (at the shortest period asked for)."""
        if self._node is None:
            raise RuntimeError("LocalExchange.every: make the exchange's node first (LocalExchange.node)")
        self._ticks[key] = check
        if period < self._period:
            if self._timer is not None:
                self._node.destroy_timer(self._timer)
            self._period = period
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._timer = self._node.create_timer(period, self._tick, clock=steady)

    def _tick(self) -> None:
        for check in list(self._ticks.values()):  # a check may end its agent's stay
            check()

    def join(self, agent: int, in_neighbors: Collection[int], node: Node,
             on_data: Callable[[int, Parcel], None]) -> None:  # fmt: skip
        """Agent ``agent`` takes its local in-neighbours' messages through ``on_data(j,
        parcel)``, in callbacks of ``node``'s executor."""
        inbox: deque[tuple[int, Parcel]] = deque()
        guard = node.create_guard_condition(lambda: self.take(agent))
        self._receivers[agent] = (on_data, inbox, guard)
        for j in in_neighbors:
            self._hearers.setdefault(j, []).append(agent)

    def leave(self, agent: int) -> None:
        """Agent ``agent`` has gone: it sends and takes nothing more."""
        self._receivers.pop(agent, None)
        self._ticks.pop(agent, None)
        for batch in (self.commands, self.states):
            if batch is not None:
                batch.gone(agent)

    def on_dds(self, agent: int, out_neighbors: Iterable[int]) -> bool:
        """Whether ``agent``'s data go on DDS too: an out-neighbour of it is in another
        process, or it is shown (a thousand agents' topics that only their own process
        hears were a publisher each to make and to announce, and a message a round)."""
        return self.shown is None or agent in self.shown or any(j not in self.hosted for j in out_neighbors)

    def alive(self, agent: int) -> bool:
        return agent in self._receivers

    def send(self, sender: int, data: bytes) -> None:
        """A message of ``sender``'s, to every hosted agent that hears it (and has not gone).
        A receiver's guard is triggered once until its callback takes what came: a round
        of a thousand agents' messages was a trigger each, a tenth of a group's time."""
        parcel = Parcel(data)
        for agent in self._hearers.get(sender, ()):
            receiver = self._receivers.get(agent)
            if receiver is not None:
                _, inbox, guard = receiver
                inbox.append((sender, parcel))
                if agent not in self._triggered:
                    self._triggered.add(agent)
                    guard.trigger()

    def take(self, agent: int, senders: Collection[int] | None = None) -> None:
        """Hand ``agent`` what came for it (only from ``senders``, if given: a round being
        closed takes its late neighbours' messages, and leaves the others'), in order."""
        receiver = self._receivers.get(agent)
        if receiver is None:
            return
        if senders is None:  # the guard's callback: what comes from now on triggers it again
            self._triggered.discard(agent)
        on_data, inbox, _ = receiver
        kept: deque[tuple[int, Parcel]] = deque()
        while inbox:
            sender, parcel = inbox.popleft()
            if senders is None or sender in senders:
                on_data(sender, parcel)
            else:
                kept.append((sender, parcel))
        inbox.extend(kept)

"""Neighbour data between agents of one process, in memory: the ``groups`` layout's
exchange inside a group.

Each message is the one the sender would publish (serialized, signed under the team's
key), handed to each in-neighbour hosted in the process through a guard condition of
the receiver's node: taken in a callback of the receiver's executor, in the order
sent, and checked as if it had come over DDS (:meth:`choirbot.communicator.Communicator`'s
``_on_data``). Rounds, waits and timeouts are the same; only the transport is a call,
and no DDS endpoint is made for it. A neighbour in another process is heard over DDS
as in every layout. An agent whose communicator is destroyed (its nodes, by a fault)
has gone: its neighbours hold, as when a process dies.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Collection, Iterable

from rclpy.node import Node


class LocalExchange:
    """The agents ``hosted`` in this process, and the messages on their way between them."""

    def __init__(self, hosted: Iterable[int]) -> None:
        self.hosted = frozenset(hosted)
        self._receivers: dict[int, tuple[Callable[[int, bytes], None], deque, object]] = {}
        self._hearers: dict[int, list[int]] = {}  # by sender: the hosted agents that hear it

    def join(self, agent: int, in_neighbors: Collection[int], node: Node,
             on_data: Callable[[int, bytes], None]) -> None:  # fmt: skip
        """Agent ``agent`` takes its local in-neighbours' messages through ``on_data(j,
        data)``, in callbacks of ``node``'s executor."""
        inbox: deque[tuple[int, bytes]] = deque()
        guard = node.create_guard_condition(lambda: self.take(agent))
        self._receivers[agent] = (on_data, inbox, guard)
        for j in in_neighbors:
            self._hearers.setdefault(j, []).append(agent)

    def leave(self, agent: int) -> None:
        """Agent ``agent`` has gone: it sends and takes nothing more."""
        self._receivers.pop(agent, None)

    def alive(self, agent: int) -> bool:
        return agent in self._receivers

    def send(self, sender: int, data: bytes) -> None:
        """A message of ``sender``'s, to every hosted agent that hears it (and has not gone)."""
        for agent in self._hearers.get(sender, ()):
            receiver = self._receivers.get(agent)
            if receiver is not None:
                _, inbox, guard = receiver
                inbox.append((sender, data))
                guard.trigger()

    def take(self, agent: int, senders: Collection[int] | None = None) -> None:
        """Hand ``agent`` what came for it (only from ``senders``, if given: a round being
        closed takes its late neighbours' messages, and leaves the others'), in order."""
        receiver = self._receivers.get(agent)
        if receiver is None:
            return
        on_data, inbox, _ = receiver
        kept: deque[tuple[int, bytes]] = deque()
        while inbox:
            sender, data = inbox.popleft()
            if senders is None or sender in senders:
                on_data(sender, data)
            else:
                kept.append((sender, data))
        inbox.extend(kept)

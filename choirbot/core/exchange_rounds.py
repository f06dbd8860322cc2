"""One agent's bookkeeping of its neighbour exchange: whose data of which round are in,
whether a round can close, which neighbours are missing, and what was dropped and why.

The transport (:mod:`choirbot.communicator`) hands every message it has read here and
asks here when to stop waiting; the rules themselves need no DDS, so they live apart
from it and are tested on their own.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from choirbot.core.naming import agent_namespace


class ExchangeMessage(NamedTuple):
    """A received message's fields (the stamp is not used); ``header``: those of its
    kind's own (an OptimizationData's solve, newest and start)."""

    sender: int
    recipient: int
    round: int
    shape: tuple[int, ...]
    payload: tuple[float, ...]
    header: tuple[int, ...] = ()


@dataclass
class _Received:
    round: int
    data: np.ndarray
    header: tuple[int, ...]


class ExchangeRounds:
    """The rounds of one agent's exchange with its in-neighbours.

    A neighbour's data count for the open round if they are of it or of a round at most
    :attr:`round_lag` older (it is *fresh*); a round is complete once every in-neighbour
    not known :attr:`missing` has fresh data in. Only a neighbour's newest data are kept.
    """

    def __init__(self) -> None:
        #: Messages dropped, by in-neighbour (the topic's) and reason.
        self.rejections: Counter[tuple[int, str]] = Counter()
        #: Shape every neighbour's data must have (None: any); other data are dropped.
        self.expected_shape: tuple[int, ...] | None = None
        #: What else is wrong with a neighbour's data, in words ("" or None: nothing); such data are dropped.
        self.payload_problem: Callable[[np.ndarray], str] | None = None
        #: Most rounds a neighbour's data may be ahead of this agent's (None: any); data
        #: further ahead are dropped: agents share a clock, so they come from an impostor
        #: (or a clock far off), and taken as the newest they would make every true
        #: message after them look out of date.
        self.max_round_lead: int | None = None
        #: How many rounds old a neighbour's data may be and still count for a round (0:
        #: its own round's only, as lockstep needs). Agents on timers tick at different
        #: phases of a period, and skip a tick while a round waits: their round numbers
        #: for the same moment differ by one or two.
        self.round_lag = 0
        #: In-neighbours silent for more than a round: a round does not wait for them.
        self.missing: set[int] = set()
        #: In-neighbours whose data have arrived at least once.
        self.heard: set[int] = set()
        #: The open round's number (-1: none opened yet).
        self.round = -1
        self._latest: dict[int, _Received] = {}

    def open(self, round_number: int | None = None) -> None:
        """Open round ``round_number`` (None: the one after the last).

        A number below the last means the clock went back (a reset): the data held are
        from another run, and are forgotten. At the first round, data that came before
        it could not be checked against it, and the implausible ones go.
        """
        round_number = self.round + 1 if round_number is None else round_number
        if round_number < self.round:
            self._latest.clear()
        first, self.round = self.round < 0, round_number
        if first:
            self._latest = {j: r for j, r in self._latest.items() if self.plausible(r.round)}

    def plausible(self, round_number: int) -> bool:
        """Whether a neighbour's round is not too far ahead of this agent's (always, before its first round)."""
        return self.max_round_lead is None or self.round < 0 or round_number <= self.round + self.max_round_lead

    def fresh(self, j: int) -> bool:
        """Whether neighbour ``j``'s newest data count for the open round."""
        return j in self._latest and self._latest[j].round >= self.round - self.round_lag

    def unanswered(self, in_neighbors: Sequence[int]) -> set[int]:
        """Those of ``in_neighbors``, not known missing, whose data for the open round are not in."""
        return {j for j in in_neighbors if j not in self.missing and not self.fresh(j)}

    def complete(self, in_neighbors: Sequence[int]) -> bool:
        """Whether the open round has all it waits for: no neighbour left :meth:`unanswered`.
        Asked after every message an agent takes, so it stops at the first one missing."""
        return all(j in self.missing or self.fresh(j) for j in in_neighbors)

    def close(self, in_neighbors: Sequence[int]) -> dict[int, np.ndarray]:
        """The open round's data, ``{j: data_j}`` for the fresh ones of ``in_neighbors``.

        It marks missing those silent for more than a round, so the next round does not
        wait for them; one heard late (last round's data just arrived) is waited for
        again, so a returning neighbour is always re-admitted.
        """
        received = {j: self._latest[j].data for j in in_neighbors if self.fresh(j)}
        self.missing = {
            j
            for j in in_neighbors
            if j not in received and (j not in self._latest or self._latest[j].round < self.round - self.round_lag - 1)
        }
        return received

    def problem(self, j: int, msg: ExchangeMessage) -> str:
        """What is wrong with ``msg``, read on neighbour ``j``'s topic, in words ("": nothing)."""
        if msg.sender != j:
            return f"sender {msg.sender} on agent {j}'s topic"
        expected = math.prod(msg.shape) if len(msg.shape) else len(msg.payload)
        if expected != len(msg.payload):
            return f"payload of {len(msg.payload)} values for shape {list(msg.shape)}"
        shape = _shape(msg)
        if self.expected_shape is not None and shape != self.expected_shape:
            return f"payload of shape {shape}, expected {self.expected_shape}"
        if not all(map(math.isfinite, msg.payload)):
            return "payload holds NaN or inf"
        if not self.plausible(msg.round):
            return f"round {msg.round} is more than {self.max_round_lead} rounds ahead of this agent's {self.round}"
        if self.payload_problem is not None:
            return self.payload_problem(np.asarray(msg.payload, dtype=float).reshape(shape))
        return ""

    def take(self, j: int, msg: ExchangeMessage) -> bool:
        """Keep ``msg`` (one without a :meth:`problem`) as neighbour ``j``'s newest data;
        False if it is not newer than what is kept (a duplicate, or out of order)."""
        last = self._latest.get(j)
        if last is not None and msg.round <= last.round:
            return False
        self._latest[j] = _Received(msg.round, np.asarray(msg.payload, dtype=float).reshape(_shape(msg)), msg.header)
        self.heard.add(j)
        return True

    def header(self, j: int) -> tuple[int, ...]:
        """The header fields of neighbour ``j``'s newest kept message."""
        return self._latest[j].header

    def reject(self, j: int, reason: str) -> None:
        """Count a message dropped from neighbour ``j``, and why."""
        self.rejections[j, reason] += 1

    @property
    def rejected(self) -> int:
        """Messages dropped, in all."""
        return self.rejections.total()

    def rejection_counts(self) -> dict[str, dict[str, int]]:
        """What was dropped, by in-neighbour and reason: ``{"agent_2": {"forged or altered": 40}}``."""
        counts: dict[str, dict[str, int]] = {}
        for (j, reason), n in sorted(self.rejections.items()):
            counts.setdefault(agent_namespace(j), {})[reason] = n
        return counts


def _shape(msg: ExchangeMessage) -> tuple[int, ...]:
    """The payload's shape: a message without one holds a flat array."""
    return tuple(msg.shape) if len(msg.shape) else (len(msg.payload),)

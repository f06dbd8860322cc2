"""A distributed-control guidance's rounds, without ROS: which round of the shared clock
a time falls on and whether its wait is over, the holds said once, the outcomes counted
(and the law's holds told to the run at once), and a time-varying graph's draws.

The node (:class:`~choirbot.guidance.distributed_control.DistributedControlGuidance`)
owns one of each and wires them to its exchange, its timers and its log; a test drives
them with plain numbers, no DDS.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from choirbot.core.alive_wait import AliveWait
from choirbot.core.graphs import active_in_neighbors, draw_number
from choirbot.core.rounds import RoundLog
from choirbot.guidance.figures import LAW_FAILING, LAW_HOLDS
from choirbot.ros.figures import hand_over

#: Why an agent held in a round (counted in its :class:`RoundOutcomes`).
HELD_NEIGHBOURS, HELD_POSE = "neighbours' data missing", "pose lost"
HELD_OUTPUT, HELD_RAISED = "law gave no usable input", "law raised"
#: ... an optimisation law's solve failed (a neighbour's round missing, too many rounds):
#: its robot holds till the next solve.
HELD_SOLVE = "solve failed"
#: The reasons that are the law's own doing.
LAW_REASONS = frozenset({HELD_OUTPUT, HELD_RAISED})
#: Sim seconds of rounds an agent's law may give nothing usable from the start before
#: it says so to the run: a run in which every agent's does ends then (nothing moves,
#: so nothing would change).
LAW_FAILING_S = 1.0
#: On timers, the fewest rounds old a neighbour's data may be and still count (see
#: ``Communicator.round_lag``): agents' ticks fall at different phases of a period.
TIMER_ROUND_LAG = 2


class Exchange(Protocol):
    """What a round needs of the neighbour exchange (:class:`~choirbot.communicator.Communicator`)."""

    timeout_sec: float
    heard: set[int]
    max_round_lead: int | None
    round_lag: int

    def round_result(self, in_neighbors: Sequence[int], final: bool) -> dict[int, np.ndarray] | None: ...
    def unanswered(self, in_neighbors: Sequence[int]) -> set[int]: ...
    def gone(self, in_neighbors: Sequence[int]) -> set[int]: ...


class PoseLike(Protocol):
    """What a notice needs of the agent's pose (:class:`~choirbot.Pose`)."""

    position: np.ndarray | None

    def age(self) -> float: ...


class Logger(Protocol):
    """What a helper that says what happens needs of its node's logger."""

    def info(self, message: str) -> bool: ...
    def warning(self, message: str) -> bool: ...
    def error(self, message: str) -> bool: ...


class RoundClock:
    """The rounds of the clock the team shares, and the one open now.

    A round is the tick of the shared clock at ``update_frequency`` that a time falls on,
    so every agent gives it the same number whenever it started. A round never blocks
    the executor: it is sent, then closed from callbacks when the last neighbour's data
    arrive (:meth:`collect`) or its wait runs out (:meth:`wait_over`), so the other
    callbacks of the process (the controller's, the odometry's) go on meanwhile.
    """

    def __init__(self, update_frequency: float, monotonic: Callable[[], float] = time.monotonic) -> None:
        self.update_frequency = update_frequency
        self.period_ns = round(1e9 / update_frequency)
        #: The last round begun (None: none yet).
        self.last: int | None = None
        self._open_since: float | None = None  # wall (monotonic) time the open round started
        self._monotonic = monotonic

    def bound(self, exchange: Exchange, lockstep: bool, lead_sec: float) -> None:
        """Say which of a neighbour's rounds count: none more than ``lead_sec`` of rounds
        ahead, and on timers its latest data if they are at most the exchange's
        ``timeout_sec`` old (at least :data:`TIMER_ROUND_LAG` rounds), so that an agent
        holds once a neighbour has been silent that long (in lockstep, the round's own)."""
        exchange.max_round_lead = math.ceil(lead_sec * self.update_frequency)
        if not lockstep:
            timeout_rounds = math.ceil(exchange.timeout_sec * self.update_frequency - 1e-9)
            exchange.round_lag = max(TIMER_ROUND_LAG, timeout_rounds)

    def begin(self, now_ns: int) -> int | None:
        """Begin the round at sim time ``now_ns``: its number, or None when it is the last
        one begun (odometry faster than the control rate, or a repeated tick)."""
        number = (now_ns + self.period_ns // 2) // self.period_ns
        if number == self.last:
            return None
        self.last = number
        return number

    def open(self) -> None:
        """The current round's data are sent: its wait starts now."""
        self._open_since = self._monotonic()

    def collect(self, exchange: Exchange, in_neighbors: Sequence[int], final: bool) -> dict[int, np.ndarray] | None:
        """The open round's data once they are all in (or ``final``: its wait ran out, what
        is in), which closes it; None while it waits, or when no round is open."""
        if self._open_since is None:
            return None
        data = exchange.round_result(in_neighbors, final)
        if data is not None:
            self._open_since = None
        return data

    def wait_over(self, exchange: Exchange, in_neighbors: Sequence[int], lockstep: bool) -> bool:
        """Whether a round is open and its wait has run out.

        On timers the wait is the exchange's ``timeout_sec`` (longer while a neighbour has
        never been heard: see :data:`~choirbot.core.alive_wait.ALIVE_WAIT_SEC`). In
        lockstep the neighbours are waited for as long as any of them is alive (or not
        heard from yet), up to ``ALIVE_WAIT_SEC``: the round closes without them after
        ``timeout_sec`` only once every one still waited for is gone (its process dead,
        or its nodes destroyed), so that a neighbour slowed by the machine's load never
        makes a run other than it would be.
        """
        if self._open_since is None:
            return False
        waited, wait = self._monotonic() - self._open_since, AliveWait(exchange.timeout_sec)
        if lockstep:  # wait on while a neighbour still waited for is alive, or not heard from yet
            waiting = exchange.unanswered(in_neighbors)
            return wait.over(waited, waiting <= exchange.heard, lambda: bool(waiting - exchange.gone(waiting)))
        return wait.over(waited, set(in_neighbors) <= exchange.heard)  # only one never heard gets its start-up


class HoldNotices:
    """What an agent says as it begins and ends holding for its neighbours' data or its
    pose: once each time, not every round of it."""

    def __init__(self, logger: Logger) -> None:
        #: The in-neighbours whose data the agent holds for (empty: it does not).
        self.missing: set[int] = set()
        #: Whether it holds for its pose, gone quiet.
        self.pose_lost = False
        self._logger = logger

    def neighbours(self, missing: set[int]) -> None:
        """This round's in-neighbours whose data are missing: say whose went, whose came back."""
        if missing == self.missing:
            return
        lost, back = missing - self.missing, self.missing - missing
        if lost:
            self._logger.warning(f"no data from neighbours {sorted(lost)}: holding position")
        if back:
            self._logger.info(f"neighbours {sorted(back)} are back")
        if not missing:
            self._logger.info("all neighbours present: resuming")
        self.missing = missing

    def pose(self, pose: PoseLike, timeout_sec: float) -> bool:
        """Whether the pose source, once heard, has been quiet for ``timeout_sec`` (wall s)
        this round: say so as it goes quiet, and as it comes back."""
        lost = pose.position is not None and pose.age() > timeout_sec
        if lost != self.pose_lost:
            self.pose_lost = lost
            if lost:
                self._logger.warning(f"no pose for {timeout_sec:g} s: holding")
            else:
                self._logger.info("pose is back: resuming")
        return lost


class RoundOutcomes(RoundLog):
    """An agent's rounds as they went, and what its run is told at once of its law's holds:
    the first of each reason, and that the law has given nothing usable in any round of
    its first :data:`LAW_FAILING_S`."""

    def __init__(self, agent: str, update_frequency: float) -> None:
        super().__init__()
        self.agent = agent
        self._failing_rounds = math.ceil(LAW_FAILING_S * update_frequency - 1e-9)

    def law_held(self, reason: str, what: str, t: float) -> None:
        """One more round held at sim time ``t`` for the law's sake (``reason``, one of
        :data:`LAW_REASONS`): ``what`` it gave or raised."""
        if not self.held[reason]:
            record = {"agent": self.agent, "reason": reason, "what": what, "t": t}
            hand_over(LAW_HOLDS, {f"{self.agent} {reason}": record})
        self.add(reason, t)
        if not self.usable and sum(self.held[r] for r in LAW_REASONS) == self._failing_rounds:
            hand_over(LAW_FAILING, {self.agent: {"what": what, "t": t}})


@dataclass(frozen=True)
class EdgeDraws:
    """A time-varying graph seen from one agent: each edge is up with ``probability``,
    drawn again every ``period_sec`` of sim time (:func:`~choirbot.core.graphs.active_in_neighbors`)."""

    agent_id: int
    in_neighbors: Sequence[int]
    n_agents: int
    probability: float
    seed: int
    period_sec: float

    def up(self, round_number: int, rate_hz: float, data: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
        """Of ``data`` (by in-neighbour), those whose edge is up in round ``round_number``
        of rounds at ``rate_hz``."""
        if self.probability >= 1:
            return data
        draw = draw_number(round_number, rate_hz, self.period_sec)
        up = active_in_neighbors(self.agent_id, self.in_neighbors, self.n_agents, draw, self.probability, self.seed)
        return {j: data[j] for j in up}

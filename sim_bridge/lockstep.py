"""The lockstep simulator's gate: which robots a step waits for, which have answered
it, which are late; when to send a step again, when to count a robot late, and when
to integrate the next step. Plain logic on wall times the caller gives (no rclpy, no
clock of its own), so that it is tested without DDS (tests/test_lockstep_gate.py).

A step is published, then waited for: every robot's command must be in before the
next is integrated, so trajectories depend on the data alone, not on the machine's
load. A robot whose commands' sender is alive, however slow, is waited for (up to
:data:`ALIVE_COMMAND_WAIT_SEC`), and so is one not heard from yet (its first command
comes with the last of its nodes' start-up); one whose sender has gone, only
``lockstep_timeout_sec`` (:class:`choirbot.core.alive_wait.AliveWait`). A robot
counted late is not waited for until its commands come back.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from choirbot.core.alive_wait import ALIVE_WAIT_SEC, AliveWait

#: Wall seconds after which a step's odometry is sent again to robots that have not
#: answered it.
RESEND_SEC = 0.25
#: Wall seconds a robot's command may take while its sender is alive
#: (choirbot.ros.qos.Liveliness), or before its first: it comes after its agent's
#: round, which may itself wait ALIVE_WAIT_SEC for a neighbour, so it outlasts that.
ALIVE_COMMAND_WAIT_SEC = ALIVE_WAIT_SEC + 2.0
#: The most the pace lets the gate fall behind its wall-clock schedule (s): later than
#: that, it catches up no further.
CATCH_UP_SEC = 0.1


@dataclass(frozen=True)
class Overdue:
    """What a look at the open step found: the robots to send it again, those counted
    late now (no longer waited for), and the wait they were given (s)."""

    resend: list[str]
    late: list[str]
    waited_for: float


class LockstepGate:
    """The open step's waits, on the wall times (monotonic seconds) it is given.

    :param timeout_sec: the wait for a robot whose commands' sender has gone.
    :param wall_per_tick: the pace, wall seconds per step at least (0: none).
    """

    def __init__(self, timeout_sec: float, wall_per_tick: float) -> None:
        self.wait = AliveWait(timeout_sec, ALIVE_COMMAND_WAIT_SEC)
        self.wall_per_tick = wall_per_tick
        self.waiting_for: set[str] = set()  # the robots the open step waits for
        self.arrived: set[str] = set()  # those whose command for it is in
        self.late: set[str] = set()  # counted late, not waited for until they send again
        self.commanded: set[str] = set()  # those whose commands have come at least once
        self.late_steps: Counter[str] = Counter()  # how often each robot was counted late
        self.opened_at: float | None = None  # when the open step was published (None: none yet)
        self._resent = 0
        self._next_due = 0.0

    def open(self, robots: Iterable[str], now: float) -> None:
        """A step published to ``robots`` at ``now``: wait for their commands (not the late ones')."""
        self.arrived.clear()
        self._resent = 0
        self.waiting_for = set(robots) - self.late
        self.opened_at = now

    def arrive(self, name: str) -> bool:
        """``name``'s command is in; whether it was late (waited for again from now on)."""
        self.arrived.add(name)
        self.commanded.add(name)
        if name not in self.late:
            return False
        self.late.discard(name)
        return True

    def look(self, now: float, alive: Callable[[str], bool]) -> Overdue:
        """The robots the open step still waits for at ``now``: those whose step is due to
        be sent again (every :data:`RESEND_SEC`), and those whose wait is over, counted
        late. ``alive(name)``: whether a robot's sender is alive (asked only past the
        timeout)."""
        overdue = sorted(self.waiting_for - self.arrived)
        waited = now - self.opened_at
        limit = self.wait.limit(waited, set(overdue) <= self.commanded, lambda: any(alive(n) for n in overdue))
        resend = []
        if overdue and waited > self._resent * RESEND_SEC + RESEND_SEC:
            self._resent += 1
            resend = overdue
        late = overdue if waited > limit else []
        self.late_steps.update(late)
        self.late.update(late)
        self.waiting_for -= set(late)
        return Overdue(resend, late, limit)

    def due(self, now: float) -> bool:
        """Whether to integrate the next step at ``now``: every robot waited for has
        answered, and the pace allows it (the step after is then due a tick later, or
        at most :data:`CATCH_UP_SEC` behind)."""
        if self.opened_at is None or not self.waiting_for <= self.arrived or now < self._next_due:
            return False
        self._next_due = max(self._next_due + self.wall_per_tick, now - CATCH_UP_SEC)
        return True

    def resume(self, now: float) -> None:
        """Unpaused at ``now``: the time paused is nobody's lateness."""
        if self.opened_at is not None:
            self.opened_at = now

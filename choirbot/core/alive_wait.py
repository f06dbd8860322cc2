"""Slow is not dead: how long to wait for what a sender owes.

A sender that is alive is waited for however slow it is (a loaded machine slows every
process), up to a bound past which it is stuck, not slow; so is one not heard from
yet (its first message comes with the end of its start-up). One that has gone (its
process dead, its node destroyed) is given up on after a short timeout. The agents'
rounds wait so for their neighbours, and the lockstep simulator for its robots'
commands (docs/speed.md#lockstep). Whether a sender is alive is the caller's to say
(:class:`choirbot.ros.qos.Liveliness`); nothing here knows of ROS.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

#: Wall seconds a round may wait for a neighbour never heard from yet (its first data
#: come with the last of start-up: discovery, first calls, on a loaded machine many
#: processes sharing two cores), and in lockstep for one that is alive, however slow:
#: past it, a neighbour is stuck, not slow.
ALIVE_WAIT_SEC = 10.0


@dataclass(frozen=True)
class AliveWait:
    """The wait for senders: ``timeout_sec`` once they have all sent at least once and
    none is alive, else ``alive_sec`` (or ``timeout_sec``, if longer)."""

    timeout_sec: float  # for senders that have gone
    alive_sec: float = ALIVE_WAIT_SEC  # for one that is alive, or not heard from yet

    def limit(self, waited: float, heard: bool, alive: Callable[[], bool] | None = None) -> float:
        """How long (s) to wait, ``waited`` seconds in, for senders ``heard`` from (each
        at least once) or not; ``alive()`` says whether any is alive, and is asked only
        once the wait has outlasted ``timeout_sec`` (it may query the graph). Without
        it, aliveness does not count: only a sender not heard from is waited for longer."""
        if heard and (waited <= self.timeout_sec or alive is None or not alive()):
            return self.timeout_sec
        return max(self.timeout_sec, self.alive_sec)

    def over(self, waited: float, heard: bool, alive: Callable[[], bool] | None = None) -> bool:
        """Whether the wait is over, ``waited`` seconds in (arguments as for :meth:`limit`)."""
        return waited > self.limit(waited, heard, alive)

"""An agent's rounds as they went: how many its law gave a usable input for, how many it
held and why, and when, so that a run counts them up to its own end.

A run ends at a sample; its agents go on computing rounds until the runner's pause
reaches the simulator (on a loaded machine, seconds of sim time more). What a law did
in those rounds is not the run's: :func:`counts_until` leaves them out.
"""

from __future__ import annotations

import math
from collections import Counter

#: A round whose law gave a usable input (the other outcomes are the reasons it held).
USABLE = "usable"


class RoundLog:
    """The rounds so far: :attr:`usable`, :attr:`held` (by reason), and the runs of one
    outcome, ``[outcome, sim time of its first round, rounds]``."""

    def __init__(self) -> None:
        self.usable = 0
        self.held: Counter[str] = Counter()
        self.runs: list[list] = []

    def add(self, outcome: str, t: float) -> None:
        """One more round, at sim time ``t``: :data:`USABLE`, or why it held."""
        if outcome == USABLE:
            self.usable += 1
        else:
            self.held[outcome] += 1
        if self.runs and self.runs[-1][0] == outcome:
            self.runs[-1][2] += 1
        else:
            self.runs.append([outcome, t, 1])

    def report(self) -> dict:
        """JSON-able: the counts, and the runs (for :func:`counts_until`)."""
        return {"usable": self.usable, "held": dict(sorted(self.held.items())), "runs": self.runs}


def counts_until(report: dict, until_s: float, period_s: float) -> dict:
    """A :meth:`RoundLog.report`'s counts of the rounds at sim times up to ``until_s``
    (rounds ``period_s`` apart): ``{"usable": n, "held": {reason: n}}``."""
    usable, held = 0, Counter()
    for outcome, first_t, rounds in report["runs"]:
        if first_t > until_s + 1e-9:
            break
        n = min(rounds, math.floor((until_s - first_t) / period_s + 1e-6) + 1)
        if outcome == USABLE:
            usable += n
        else:
            held[outcome] += n
    return {"usable": usable, "held": dict(sorted(held.items()))}

"""The robots' contacts: how the worlds find the pairs in contact (pybullet's contact
points, or footprints that overlap), and the simulator's log of them, per pair its
runs of consecutive clock ticks in contact. Runs, not a count, so that a run's figures
can be cut at any sim time (:func:`choirbot.core.metrics.contacts_until`: the runner
judges a run up to its end, which may come before the simulator stops).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pybullet as pb

from choirbot.core.metrics import contacts_until
from choirbot.core.proximity import close_pairs


def contact_pairs(client: int, names_by_body: dict[int, str]) -> list[tuple[str, str]]:
    """Pairs of named bodies with contact points after a pybullet world's last step."""
    pairs = set()
    for contact in pb.getContactPoints(physicsClientId=client):
        a, b = names_by_body.get(contact[1]), names_by_body.get(contact[2])
        if a is not None and b is not None and a != b:
            pairs.add((min(a, b), max(a, b)))
    return sorted(pairs)


def close_names(names: list[str], xy: np.ndarray, distance: float) -> list[tuple[str, str]]:
    """Pairs of names whose points are closer than ``distance`` in the plane, by index
    (a < b), in order (:func:`choirbot.core.proximity.close_pairs`)."""
    return [(names[a], names[b]) for a, b in close_pairs(xy, distance).tolist()]


class ContactLog:
    """Per pair of robots in contact (``"a-b"``), its runs of consecutive clock ticks,
    [first, last] (tick k ends at k clock periods of sim time)."""

    def __init__(self) -> None:
        self.runs: dict[str, list[list[int]]] = {}

    def add(self, touching: list[tuple[str, str]], tick: int) -> list[str]:
        """The pairs ``touching`` at the end of ``tick``; returns those that never touched before."""
        pairs = [f"{a}-{b}" for a, b in touching]
        new = sorted(p for p in pairs if p not in self.runs)
        for pair in pairs:
            runs = self.runs.setdefault(pair, [])
            if runs and runs[-1][1] == tick - 1:
                runs[-1][1] = tick
            else:
                runs.append([tick, tick])
        return new

    def figures(self, tick_ns: int, sim_time_ns: int) -> dict[str, Any]:
        """What the run is told: the contacts up to ``sim_time_ns``, and the runs themselves."""
        return {**contacts_until(self.runs, tick_ns, sim_time_ns), "tick_ns": tick_ns, "runs": self.runs}

"""Whether a real-time run kept real time: its simulator's sim time against the wall clock.

A real-time run (a rehearsal, ``--rtf 1``) is only as real as the machine lets it be.
The simulator logs where its clock was on the wall clock (:class:`PaceLog`), and
:func:`pace_report` says how fast the run went against its target, how much longer it
took in wall time, and when, in sim time, it fell below :data:`KEPT_FRACTION` of the
target. Below that, whatever counts wall time (a robot's watchdog, an exchange's
timeout) counted it faster than the robots moved.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The fraction of its target pace under which a stretch of a run did not keep it.
KEPT_FRACTION = 0.9
#: The stretches judged, in sim seconds.
STRETCH_S = 1.0
#: How often the log takes a sample, in sim nanoseconds.
SAMPLE_NS = 100_000_000
#: Slow stretches a report lists (the slowest first); the rest are counted.
LISTED = 5


@dataclass
class PaceLog:
    """(sim s, wall s) every :data:`SAMPLE_NS` of sim time while the simulator runs, in
    segments: a pause ends one, the next step starts another (time paused is not pace)."""

    segments: list[list[tuple[float, float]]] = field(default_factory=list)
    _running: bool = False

    def tick(self, sim_ns: int, wall_s: float) -> None:
        """A step ended at ``sim_ns`` at ``wall_s`` (monotonic)."""
        if not self._running:
            self.segments.append([])
            self._running = True
        if sim_ns % SAMPLE_NS == 0 or not self.segments[-1]:
            self.segments[-1].append((sim_ns * 1e-9, wall_s))

    def pause(self) -> None:
        self._running = False

    def figures(self) -> dict:
        """As handed over to the run (:mod:`choirbot.ros.figures`)."""
        return {"segments": [[[round(s, 9), round(w, 6)] for s, w in seg] for seg in self.segments if len(seg) > 1]}


def pace_report(segments: list[list[list[float]]], target: float) -> dict:
    """How a run with ``target`` sim seconds per wall second went, from its
    :class:`PaceLog`'s ``segments``: ``achieved`` (sim over wall time, pauses left out),
    ``kept`` (no stretch of :data:`STRETCH_S` below :data:`KEPT_FRACTION` of the target),
    ``late_s`` (wall seconds beyond what the target allowed) and ``slow`` (the slowest
    such stretches, merged where they touch: sim time from, to, and the pace there)."""
    sim = wall = 0.0
    stretches: list[tuple[float, float, float]] = []  # from sim s, to sim s, wall s spent
    for segment in segments:
        (s0, w0), (s1, w1) = segment[0], segment[-1]
        sim, wall = sim + s1 - s0, wall + w1 - w0
        start = (s0, w0)
        for s, w in segment[1:]:  # stretches end at whole multiples of STRETCH_S, or with their segment
            if abs(s / STRETCH_S - round(s / STRETCH_S)) < 1e-6 or (s, w) == (s1, w1):
                if s - start[0] >= STRETCH_S / 2 - 1e-9:  # a stretch's tail of under half is too short to judge
                    stretches.append((start[0], s, w - start[1]))
                start = (s, w)
    slow: list[tuple[float, float, float]] = []
    for s_from, s_to, spent in stretches:
        if (s_to - s_from) < KEPT_FRACTION * target * spent:
            if slow and abs(slow[-1][1] - s_from) < 1e-9:
                s_from, spent = slow[-1][0], slow.pop()[2] + spent
            slow.append((s_from, s_to, spent))
    slowest = sorted(slow, key=lambda r: (r[1] - r[0]) / r[2])[:LISTED]
    return {
        "target": target,
        "achieved": round(sim / wall, 3) if wall > 0 else None,
        "kept": not slow,
        "late_s": round(max(wall - sim / target, 0.0), 3),
        "slow": [{"from_s": round(a, 3), "to_s": round(b, 3), "pace": round((b - a) / w, 3)} for a, b, w in slowest],
        "slow_stretches": len(slow),
    }


def wall_at(segments: list[list[list[float]]], sim_s: float) -> float:
    """The wall time (monotonic s, the simulator's clock) at which the run's sim time
    was ``sim_s``, between the log's samples linearly: to judge what counts wall time
    (a watchdog) in its own frame.

    :raises ValueError: for a sim time no segment holds.
    """
    for segment in segments:
        if segment[0][0] <= sim_s <= segment[-1][0]:
            sims = [s for s, _ in segment]
            return float(np.interp(sim_s, sims, [w for _, w in segment]))
    raise ValueError(f"sim time {sim_s:g} s is not in the pace log")


def pace_line(report: dict) -> str:
    """The report in words, for a run that did not keep its pace."""
    target, worst, n = report["target"], report["slow"][0], report["slow_stretches"]
    pace = "real time" if target == 1 else f"its pace of {target:g} sim s per wall s"
    return (
        f"the run did not keep {pace}: {report['achieved'] / target:.2f}x of it, {report['late_s']:.1f} s late in "
        f"wall time; slowest from t = {worst['from_s']:g} to {worst['to_s']:g} s of sim time, at "
        f"{worst['pace'] / target:.2f}x ({n} stretch{'es' if n > 1 else ''} under {KEPT_FRACTION:g}x in all). "
        "Wall-clock timeouts (a watchdog's, the exchange's) ran fast against sim time there"
    )

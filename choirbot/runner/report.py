"""A run's report: ``metrics.json`` from the samples and what every process handed over
(:mod:`choirbot.ros.figures`); its pictures are :mod:`choirbot.runner.drawing`'s."""

from __future__ import annotations

import resource
import time
from collections import Counter

import numpy as np

from choirbot.core.groups import id_ranges
from choirbot.core.metrics import contacts_until, summarize
from choirbot.core.recording import positions_of
from choirbot.core.rounds import counts_until
from choirbot.guidance.distributed_control import HELD_RAISED, LAW_REASONS
from choirbot.guidance.figures import HELD_STEPS, LAW_HOLDS, REJECTED
from choirbot.ros.figures import GROUP_BUSY, PUBLISHED, REJECTED_COMMANDS
from choirbot.ros.group_states import group_state_topic
from choirbot.runner.events import Events
from choirbot.runner.plan import Plan
from choirbot.runner.stepping import Stepped
from choirbot.safety.figures import SAFETY_FILTER, WATCHDOG
from sim_bridge.figures import CONTACTS, LATE_STEPS


class CpuClock:
    """CPU seconds of this process and of the children it waited for, since made: a
    process that runs several runs (or installed the project first) counts each apart."""

    def __init__(self) -> None:
        self._start = self._now()

    @staticmethod
    def _now() -> float:
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        return children.ru_utime + children.ru_stime + time.process_time()

    def elapsed(self) -> float:
        return self._now() - self._start


def sample_metrics(plan: Plan, times: np.ndarray, states: np.ndarray, figures: dict) -> dict:
    """What the samples (``times`` (T,), ``states`` (T, N, 7), up to the run's end) say:
    the law's metric, distances, final positions and the run's safety."""
    sc = plan.scenario
    metrics = summarize(times, positions_of(states, sc.model.dims), sc, plan.convergence, sc.tolerance_m, sc.hold_s)
    metrics["safety"] = safety_report(plan, metrics["min_pairwise_distance_m"], round(times[-1] * 1e9), figures)
    return metrics


def safety_report(plan: Plan, closest: float, end_ns: int, figures: dict) -> dict:
    """How close robots came between their footprints (``closest``: centre to centre,
    as ``summarize`` found it), the simulator's contacts up to the run's end (sim time
    ``end_ns``), and what each safety filter did."""
    contacts = figures.get(CONTACTS)
    report: dict = {
        "min_footprint_gap_m": round(closest - 2 * plan.scenario.model.footprint_radius, 4),
        "contacts": contacts_until(contacts["runs"], contacts["tick_ns"], end_ns) if contacts else {},
    }
    safety = plan.scenario.safety
    if safety is not None:
        filters = figures.get(SAFETY_FILTER, {})
        report["filter"] = {**vars(safety), "agents": filters}
        for key in ("changed", "braked", "deadlocks"):
            report["filter"][key] = sum(f[key] for f in filters.values())
        report["filter"]["active_s_max"] = max((f["active_s"] for f in filters.values()), default=0.0)
    return report


def performance(plan: Plan, stepped: Stepped, clock_hz: float, figures: dict, cpu_s: float) -> dict:
    """Speed of the run, from the end sample and what each process handed over as it
    stopped: the real-time factor, the achieved guidance rate, messages per wall second,
    the CPU of every process, late robots (lockstep)."""
    sim_s, wall_s = stepped.sim_s, stepped.wall_s
    published = figures.get(PUBLISHED, {})
    stepped_s = (published.get("/clock", 1) - 1) / clock_hz  # the simulator's steps
    inputs = [published.get(f"/{ns}/{plan.scenario.input}", 0) for ns in plan.scenario.namespaces]
    return {
        "sim_time_s": round(sim_s, 3),
        "stepping_wall_time_s": round(wall_s, 3),
        "real_time_factor": round(sim_s / wall_s, 3) if wall_s > 0 else None,
        "guidance_rate_hz": round(sum(inputs) / len(inputs) / stepped_s, 2) if stepped_s > 0 else None,
        "messages_published": sum(published.values()),
        "messages_per_wall_s": round(sum(published.values()) / wall_s, 1) if wall_s > 0 else None,
        "cpu_s": round(cpu_s, 2),
        "late_steps": figures.get(LATE_STEPS, {}),
    }


def group_busy_report(plan: Plan, figures: dict, events: Events) -> dict:
    """In lockstep groups, by group: its agents, and the share of its stepping's wall
    time its process was at work (not waiting for data: its executor's idle time left
    out). With two groups or more the busiest is named: the others wait for its agents'
    commands and data, so a group that cannot keep up, with more agents or a busier
    core than the others, is what the whole team steps at."""
    topics = {group_state_topic(g): g for g in range(len(plan.groups))}
    busy = {topics[t]: b for t, b in figures.get(GROUP_BUSY, {}).items() if t in topics and b["wall_s"] > 0}
    report = {f"group_{g}": {"agents": id_ranges(plan.groups[g]), "busy_share": round(b["busy_s"] / b["wall_s"], 3),
                             "stepping_wall_s": b["wall_s"]} for g, b in sorted(busy.items())}  # fmt: skip
    if len(report) > 1:
        ranked = sorted(report.items(), key=lambda item: -item[1]["busy_share"])
        (name, worst), others = ranked[0], ranked[1:]
        rest = ", ".join(f"{n}: {g['busy_share']:.0%}" for n, g in others)
        events.note(f"the busiest group: {name} (agents {worst['agents']}), at work {worst['busy_share']:.0%} of its "
                    f"stepping's wall time ({rest})")  # fmt: skip
    return report


def rounds_until(figures: dict, until_s: float, period_s: float) -> dict[str, dict]:
    """Each agent's rounds up to sim time ``until_s``, the run's end (rounds ``period_s``
    apart), as its node handed them over: usable, and held by reason. What happened
    after the end is not the run's (:func:`choirbot.core.rounds.counts_until`)."""
    return {ns: counts_until(r, until_s, period_s) for ns, r in figures.get(HELD_STEPS, {}).items()}


def failed_laws(figures: dict, rounds: dict[str, dict], until_s: float) -> dict[str, list[str]]:
    """The agents whose law raised by sim time ``until_s``, the run's end
    (``law_raised``), and those whose law never gave a usable input in their ``rounds``
    up to then (``law_never_usable``: :func:`rounds_until`), as they handed over; only
    those there are. A run with any is no success."""
    holds = figures.get(LAW_HOLDS, {}).values()
    failed = {
        "law_raised": sorted({r["agent"] for r in holds if r["reason"] == HELD_RAISED and r["t"] <= until_s + 1e-9}),
        "law_never_usable": sorted(ns for ns, r in rounds.items() if r["usable"] == 0 and set(r["held"]) & LAW_REASONS),
    }
    return {key: agents for key, agents in failed.items() if agents}


def flight_report(flight: dict, events: Events) -> dict:
    """A flying team's flight: each flyer's phases, (sim time, phase), the physics steps
    with a motor clamped, and the flyers that crashed (said at once)."""
    phases = {name: value for name, value in flight.items() if isinstance(value, list)}
    crashed = sorted(name for name, value in phases.items() if any(phase == "crashed" for _, phase in value))
    if crashed:
        events.warning(f"warning: {', '.join(crashed)} crashed (tilted over, down on the floor while flying, or "
                       "against another flyer)")  # fmt: skip
    return {"phases": dict(sorted(phases.items())), "crashed": crashed,
            "clamped_motor_steps": flight.get("clamped_motor_steps", 0)}  # fmt: skip


def held_report(figures: dict, until_s: float, period_s: float, events: Events) -> dict:
    """Each agent's rounds up to the run's end, sim time ``until_s`` (``held_steps``:
    :func:`rounds_until`), and the agents whose law raised or never gave a usable input
    (:func:`failed_laws`: said, and the run is no success)."""
    rounds = rounds_until(figures, until_s, period_s)
    failed = failed_laws(figures, rounds, until_s)
    raised = failed.get("law_raised", [])
    never = [ns for ns in failed.get("law_never_usable", []) if ns not in raised]
    said = ([f"the law of {', '.join(raised)} raised"] if raised else []) + (
        [f"the law of {', '.join(never)} never gave a usable input"] if never else []
    )
    if said:
        events.warning(f"warning: {'; '.join(said)}: the run is no success")
    return {"held_steps": rounds, **failed}


def traffic_report(authenticated: bool, figures: dict) -> dict:
    """The team's traffic: whether the run gave its agents a key (its own, or the
    user's); every neighbour message an agent dropped, by agent, by the neighbour
    whose topic it came on, and by reason; every command an agent's node dropped, by
    the topic it came on and by reason; totals by reason."""
    rejected, commands = figures.get(REJECTED, {}), figures.get(REJECTED_COMMANDS, {})
    totals: Counter[str] = Counter()
    for topics in rejected.values():
        for reasons in topics.values():
            totals.update(reasons)
    for reasons in commands.values():
        totals.update(reasons)
    return {
        "authenticated": authenticated,
        "rejected": dict(sorted(rejected.items())),
        "rejected_commands": dict(sorted(commands.items())),
        "rejected_by_reason": dict(totals),
    }


def rehearsal_report(plan: Plan, judged_from: str, figures: dict) -> dict:
    """How a rehearsal was judged, and what each robot's watchdog did."""
    return {
        "judged_from": judged_from,
        "guidance_rate_hz": plan.scenario.rate_hz,
        "watchdogs": figures.get(WATCHDOG, {}),
    }

"""The verdict on a soak run: what it had to do, by its fault, against its scenario's
idle ``single`` run (the reference) where it has no fault that changes the run."""

from __future__ import annotations

from dataclasses import dataclass, field

from choirbot.core.naming import agent_namespace
from choirbot.soak.draw import (
    FULL_DISK,
    KILL_AGENT,
    KILL_RUNNER,
    KILL_RUNNER_IN_STOP,
    KILL_SIMULATOR,
    NO_FAULT,
    READ_ONLY_DISK,
    STOP_AGENT,
)
from choirbot.soak.execute import Outcome

#: What a run that crashed prints: a run that fails says why in words, never a traceback.
TRACEBACK = "Traceback (most recent call last)"
NO_SPACE, READ_ONLY = "No space left on device", "Read-only file system"
#: A robot whose agent was killed is stopped: no faster than this at the run's end (m/s).
STOPPED_MPS = 0.05


@dataclass
class Verdict:
    """``problems``: what the run got wrong (none: it passed); ``notes``: what it said
    that is worth counting (a run that did not keep real time, and said so)."""

    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: The fault as it came about: a disk that was big enough, a runner that ended
    #: before its killer came, made runs without a fault.
    effective_fault: str = NO_FAULT

    @property
    def passed(self) -> bool:
        return not self.problems


def judge(o: Outcome, reference: Outcome, bound_s: float) -> Verdict:
    """``o`` against ``reference`` (its scenario's idle ``single`` run without a fault)."""
    v = Verdict(effective_fault=_effective(o))
    if o.exit_code is None:
        v.problems.append(f"outlived its bound of {bound_s:g} s: killed, every thread's stack in its logs")
        return v
    v.problems += [f"left behind: {what}" for what in o.left]
    if o.metrics_state == "half-written":
        v.problems.append("a half-written metrics.json")
    if TRACEBACK in o.console:
        v.problems.append("a traceback on the console")
    if o.keys and not o.run.kills_runner:
        v.problems.append(f"left its team key behind: {[str(k) for k in o.keys]}")
    {
        NO_FAULT: _no_fault,
        KILL_AGENT: _killed_agent,
        STOP_AGENT: _stopped_agent,
        KILL_SIMULATOR: _killed_simulator,
        KILL_RUNNER: _killed_runner,
        KILL_RUNNER_IN_STOP: _killed_runner,
        FULL_DISK: _full_disk,
        READ_ONLY_DISK: _read_only,
    }[v.effective_fault](o, reference, v)
    return v


def _effective(o: Outcome) -> str:
    fault = o.run.fault
    if fault == KILL_RUNNER and o.exit_code != -9:  # it ended before its killer came
        return NO_FAULT
    if fault == KILL_RUNNER_IN_STOP and o.exit_code != -9:  # ... or before its stop
        return STOP_AGENT
    if fault == FULL_DISK and o.exit_code in (0, 1) and NO_SPACE not in o.console:  # the disk was big enough
        return NO_FAULT
    return fault


def _complete(o: Outcome, v: Verdict) -> bool:
    if o.metrics is None or not o.metrics.get("complete"):
        end = (o.metrics or {}).get("end_reason", "no metrics.json")
        v.problems.append(f"did not run to its end: {end} (exit code {o.exit_code})")
        return False
    return True


def _no_fault(o: Outcome, reference: Outcome, v: Verdict) -> None:
    if not _complete(o, v):
        return
    if o.run.lockstep:
        if o.exit_code != reference.exit_code:
            v.problems.append(f"exit code {o.exit_code}, the idle single run's {reference.exit_code}")
        if o.trajectories != reference.trajectories:
            end, ref = o.metrics.get("sim_time_s"), (reference.metrics or {}).get("sim_time_s")
            v.problems.append(f"ended elsewhere than the idle single run (t = {end} s against {ref} s; "
                              f"trajectories.csv differs)")  # fmt: skip
        return
    pace = o.metrics.get("real_time")
    if pace is None:
        v.problems.append("a rehearsal without its real-time report")
    elif not pace["kept"]:
        said = "did not keep real time" in o.console
        v.notes.append("did not keep real time" + ("" if said else ", and did not say so"))
        if not said:
            v.problems.append(f"did not keep real time ({pace['achieved']}x) and did not say so")


def _named(o: Outcome, v: Verdict, key: str) -> bool:
    """The run went to its end, and its fault report names its agent ``key`` (killed, stopped)."""
    if not _complete(o, v):
        return False
    ns = agent_namespace(o.run.agent)
    if o.metrics.get("fault", {}).get(key) != ns:
        v.problems.append(f"its fault report does not name {ns} {key}: {o.metrics.get('fault')}")
        return False
    return True


def _killed_agent(o: Outcome, reference: Outcome, v: Verdict) -> None:
    if not _named(o, v, "killed"):
        return
    flight, fault = o.metrics.get("flight"), o.metrics["fault"]
    if flight is not None:  # a flyer lands
        phases = flight["phases"].get(o.run.robot, [])
        if not phases or phases[-1][1] != "landed":
            v.problems.append(f"{o.run.robot} did not land: {phases[-3:]}")
    elif (fault.get("killed_robot_final_speed_mps") or 0.0) > STOPPED_MPS:
        v.problems.append(f"{o.run.robot} not stopped: {fault['killed_robot_final_speed_mps']} m/s at the end")


def _stopped_agent(o: Outcome, reference: Outcome, v: Verdict) -> None:
    if not _named(o, v, "stopped"):
        return
    if o.run.layout == "single" and o.trajectories != reference.trajectories:  # the whole team stood still
        v.problems.append("the team's process stopped and resumed, yet it ended elsewhere than the idle single run")


def _killed_simulator(o: Outcome, reference: Outcome, v: Verdict) -> None:
    if o.exit_code != 1 or "killed the simulator's process" not in o.console:
        v.problems.append(f"the simulator's death not named (exit code {o.exit_code})")
    if o.metrics is None or (o.metrics.get("fault") or {}).get("killed") != "simulator":
        v.problems.append("no fault report naming the simulator in metrics.json")


def _killed_runner(o: Outcome, reference: Outcome, v: Verdict) -> None:
    """Killed: nothing of it left (judged for every run), no half-written results."""


def _full_disk(o: Outcome, reference: Outcome, v: Verdict) -> None:
    if o.exit_code not in (1, 2):
        v.problems.append(f"a full disk ended it with exit code {o.exit_code}")
    if NO_SPACE not in o.console:
        v.problems.append("a full disk not named")


def _read_only(o: Outcome, reference: Outcome, v: Verdict) -> None:
    if o.exit_code != 2 or READ_ONLY not in o.console:
        v.problems.append(f"a read-only disk not named before the run, with exit code 2 (got {o.exit_code})")

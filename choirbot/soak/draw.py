"""The runs of a soak, drawn from its seed: which scenario, in which layout, with which
fault, when; and the command line that runs each, as a user would type it."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

NO_FAULT = "none"
KILL_AGENT, STOP_AGENT, KILL_SIMULATOR = "kill agent", "stop agent", "kill simulator"
KILL_RUNNER, FULL_DISK, READ_ONLY_DISK = "kill runner", "full disk", "read-only disk"
#: An agent's process stopped, and the runner killed while it is (nobody left to resume it).
KILL_RUNNER_IN_STOP = "kill runner in a stop"
#: Each fault, and how often it is drawn (out of the weights' sum).
FAULTS = {NO_FAULT: 4, KILL_AGENT: 2, STOP_AGENT: 2, KILL_SIMULATOR: 1, KILL_RUNNER: 1, KILL_RUNNER_IN_STOP: 1,
          FULL_DISK: 1, READ_ONLY_DISK: 1}  # fmt: skip
#: What the runner prints once it has stopped an agent's processes.
STOPPED_LINE = "fault injected: stopped"
#: The runner's faults, as its command line names them.
RUNNER_FAULTS = (KILL_AGENT, STOP_AGENT, KILL_SIMULATOR)
LOCKSTEP_LAYOUTS = ("single", "per-agent", "per-node")
REHEARSAL = "rehearsal"
#: The largest team run ``per-node`` (three processes a robot). Every participant
#: discovers every other, so start-up grows with the square of the processes: 24
#: robots per node (74 processes) took more than the runner's 60 s start-up timeout on
#: an idle 2-core machine here. Hosting many agents a process is what makes big teams start.
PER_NODE_MAX_ROBOTS = 12
#: A full disk's size is drawn between these (bytes): from too small for the run's first
#: file to nearly enough for all of them.
DISK_BYTES = (2 * 1024, 64 * 1024)


@dataclass(frozen=True)
class ScenarioFacts:
    """What a soak needs to know of a scenario: its file, its robots' names, and whether
    it can be rehearsed (an optimisation law cannot yet)."""

    path: Path
    robots: tuple[str, ...]
    rehearsal: bool


@dataclass(frozen=True)
class SoakRun:
    """One run of a soak: its ``index`` among the runs of ``seed``, what it runs for how
    long (sim s), in which layout (or a rehearsal), and its fault: an agent (killed, or
    stopped for ``stop_s`` wall s; ``robot``: its robot's name) at sim time ``at_s``, the simulator killed then, the
    runner killed ``kill_after`` of its idle run's wall time in, or its results folder
    on a disk of ``disk_bytes`` (full) or a read-only one; or killed ``kill_after`` of
    its agent's stop into it."""

    index: int
    seed: int
    scenario: Path
    layout: str
    fault: str
    duration_s: float
    agent: int | None = None
    robot: str | None = None
    at_s: float | None = None
    stop_s: float | None = None
    kill_after: float | None = None
    disk_bytes: int | None = None

    @property
    def name(self) -> str:
        return f"{self.index:04d}-{self.scenario.stem}-{self.layout}-{self.fault.replace(' ', '-')}"

    @property
    def lockstep(self) -> bool:
        return self.layout != REHEARSAL

    @property
    def stops(self) -> bool:
        """Whether an agent's processes are stopped (and resumed)."""
        return self.fault in (STOP_AGENT, KILL_RUNNER_IN_STOP)

    @property
    def kills_runner(self) -> bool:
        return self.fault in (KILL_RUNNER, KILL_RUNNER_IN_STOP)

    def argv(self, folder: Path) -> list[str]:
        """The run's command line (``choirbot run``), its results in ``folder``."""
        argv = [sys.executable, "-m", "choirbot.cli", "run", str(self.scenario), "--out", str(folder), "--no-plots",
                "--duration", f"{self.duration_s:g}"]  # fmt: skip
        argv += ["--rehearsal"] if self.layout == REHEARSAL else ["--layout", self.layout]
        if self.fault == KILL_AGENT:
            argv += ["--kill-agent", str(self.agent), "--at", f"{self.at_s:g}"]
        elif self.stops:
            argv += ["--stop-agent", str(self.agent), "--stop-for", f"{self.stop_s:g}", "--at", f"{self.at_s:g}"]
        elif self.fault == KILL_SIMULATOR:
            argv += ["--kill-simulator", "--at", f"{self.at_s:g}"]
        return argv

    def reproduce(self, scenarios: list[Path], duration_s: float) -> str:
        """The command that runs this one again, alone."""
        names = " ".join(str(p) for p in scenarios)
        return (f"python3 run.py python scripts/soak.py --seed {self.seed} --only {self.index} "
                f"--duration {duration_s:g} --scenarios {names}")  # fmt: skip


def draw_run(seed: int, index: int, scenarios: list[ScenarioFacts], duration_s: float) -> SoakRun:
    """Run ``index`` of soak ``seed``: drawn from both alone, so a run is drawn the same
    however many a soak has (``--only`` reruns it)."""
    rng = np.random.default_rng([seed, index])
    facts = scenarios[int(rng.integers(len(scenarios)))]
    lockstep = LOCKSTEP_LAYOUTS if len(facts.robots) <= PER_NODE_MAX_ROBOTS else LOCKSTEP_LAYOUTS[:2]
    layouts = lockstep + ((REHEARSAL,) if facts.rehearsal else ())
    layout = layouts[int(rng.integers(len(layouts)))]
    kinds, weights = list(FAULTS), np.array(list(FAULTS.values()), dtype=float)
    fault = kinds[int(rng.choice(len(kinds), p=weights / weights.sum()))]
    run = {"index": index, "seed": seed, "scenario": facts.path, "layout": layout, "fault": fault,
           "duration_s": duration_s}  # fmt: skip
    at = round(float(rng.uniform(0.2, 0.6)) * duration_s, 2)  # early enough that the fault's effect is seen
    if fault in (KILL_AGENT, STOP_AGENT, KILL_RUNNER_IN_STOP):
        agent = int(rng.integers(len(facts.robots)))
        run.update(agent=agent, robot=facts.robots[agent], at_s=at)
    if fault in (STOP_AGENT, KILL_RUNNER_IN_STOP):
        run["stop_s"] = round(float(rng.uniform(0.5, 4.0)), 1)
    if fault == KILL_RUNNER_IN_STOP:
        run["kill_after"] = round(float(rng.uniform(0.0, 0.9)), 2)  # of the stop
    if fault == KILL_SIMULATOR:
        run["at_s"] = at
    if fault == KILL_RUNNER:
        run["kill_after"] = round(float(rng.uniform(0.1, 1.3)), 2)  # in start-up, the run, or its teardown
    if fault == FULL_DISK:
        run["disk_bytes"] = int(rng.integers(*DISK_BYTES))
    return SoakRun(**run)

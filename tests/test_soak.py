"""The soak (choirbot.soak): its draws from a seed, its verdicts, and ten real runs of it
under every kind of fault, each judged against its scenario's idle single run."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from choirbot.core.naming import agent_namespace
from choirbot.soak.draw import (
    FAULTS,
    FULL_DISK,
    KILL_AGENT,
    KILL_RUNNER,
    NO_FAULT,
    READ_ONLY_DISK,
    STOP_AGENT,
    ScenarioFacts,
    draw_run,
)
from choirbot.soak.execute import Outcome, can_mount
from choirbot.soak.judge import judge

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = [ROOT / "choirbot_examples" / "scenarios" / f"{name}.yaml"
             for name in ("hexagon", "bearing_formation", "quadrotor_bearing", "mpc")]  # fmt: skip
FACTS = [ScenarioFacts(path, tuple(agent_namespace(i) for i in range(4)), path.stem != "mpc") for path in SCENARIOS]
#: This seed's first :data:`RUNS` runs hold every fault, every layout and every one of
#: SCENARIOS (of the seeds below 200, three do in ten: 13, 91 and 117; 91 has mpc's
#: solver under a read-only disk and a killed simulator).
SEED, RUNS = 91, 10


def test_a_run_is_drawn_from_its_seed_and_index_alone():
    assert draw_run(SEED, 7, FACTS, 3.0) == draw_run(SEED, 7, FACTS, 3.0)
    assert draw_run(SEED, 7, FACTS, 3.0) != draw_run(SEED + 1, 7, FACTS, 3.0)
    runs = [draw_run(SEED, k, FACTS, 3.0) for k in range(RUNS)]
    assert {r.fault for r in runs} == set(FAULTS) and len({r.scenario for r in runs}) == len(SCENARIOS)
    assert {r.layout for r in runs} == {"single", "per-agent", "per-node", "rehearsal"}
    assert not any(r.layout == "rehearsal" and r.scenario.stem == "mpc" for r in runs)  # an optimisation law


def test_each_fault_is_the_command_lines():
    runs = {r.fault: r for r in (draw_run(SEED, k, FACTS, 3.0) for k in range(40))}
    folder = Path("/x")
    kill, stop = runs[KILL_AGENT].argv(folder), runs[STOP_AGENT].argv(folder)
    assert kill[kill.index("--kill-agent") + 1] == str(runs[KILL_AGENT].agent) and "--at" in kill
    assert "--stop-for" in stop and float(stop[stop.index("--stop-for") + 1]) == runs[STOP_AGENT].stop_s
    assert all(flag not in runs[f].argv(folder) for f in (NO_FAULT, KILL_RUNNER, FULL_DISK, READ_ONLY_DISK)
               for flag in ("--kill-agent", "--stop-agent", "--kill-simulator"))  # fmt: skip
    assert "--duration" in kill and "--no-plots" in kill


def outcome(fault: str, **fields) -> Outcome:
    run = replace(draw_run(SEED, 0, FACTS, 3.0), fault=fault, layout="per-agent")
    metrics = {"complete": True, "sim_time_s": 3.0}
    base = {"run": run, "folder": Path("/x"), "exit_code": 1, "wall_s": 2.0, "console": "", "metrics": metrics,
            "metrics_state": "complete", "trajectories": b"t\n1\n"}  # fmt: skip
    return Outcome(**{**base, **fields})


def test_a_run_without_a_fault_must_end_where_the_idle_single_run_ends_to_the_bit():
    reference = outcome(NO_FAULT)
    assert judge(outcome(NO_FAULT), reference, 60).passed
    verdict = judge(outcome(NO_FAULT, trajectories=b"t\n1.0000000000000002\n"), reference, 60)
    assert verdict.problems == ["ended elsewhere than the idle single run (t = 3.0 s against 3.0 s; "
                                "trajectories.csv differs)"]  # fmt: skip


def test_a_hang_a_leftover_a_half_written_result_or_a_traceback_fails_a_run():
    reference = outcome(NO_FAULT)
    assert "outlived its bound of 60 s" in judge(outcome(NO_FAULT, exit_code=None), reference, 60).problems[0]
    assert judge(outcome(NO_FAULT, left=["process 7: python"]), reference, 60).problems == [
        "left behind: process 7: python"
    ]
    half = outcome(KILL_RUNNER, exit_code=-9, metrics=None, metrics_state="half-written")
    assert "a half-written metrics.json" in judge(half, reference, 60).problems
    crashed = outcome(NO_FAULT, console="Traceback (most recent call last):\n  ...")
    assert "a traceback on the console" in judge(crashed, reference, 60).problems


def test_a_fault_that_did_not_come_about_is_judged_as_none():
    """A runner that ended before its killer came, a disk big enough: runs without a fault."""
    reference = outcome(NO_FAULT)
    assert judge(outcome(KILL_RUNNER, exit_code=1), reference, 60).effective_fault == NO_FAULT
    assert judge(outcome(FULL_DISK, exit_code=1), reference, 60).effective_fault == NO_FAULT
    full = outcome(FULL_DISK, exit_code=1, console="error: ...: No space left on device", metrics=None)
    assert judge(full, reference, 60).effective_fault == FULL_DISK and judge(full, reference, 60).passed


#: The seed's first runs in two halves, by scenario: each half runs the idle reference
#: of each of its scenarios once, so the two run four references, not one of each
#: scenario each; mpc's runs (a solver's) with the fewer others.
HALVES = {"mpc, bearing": lambda stem: stem in ("mpc", "bearing_formation"),
          "hexagon, quadrotor": lambda stem: stem in ("hexagon", "quadrotor_bearing")}  # fmt: skip


def half(name: str) -> list[int]:
    return [k for k in range(RUNS) if HALVES[name](draw_run(SEED, k, FACTS, 3.0).scenario.stem)]


def test_the_soak_s_halves_are_the_seed_s_first_runs_in_two():
    assert sorted(half("mpc, bearing") + half("hexagon, quadrotor")) == list(range(RUNS))
    assert (len(half("mpc, bearing")), len(half("hexagon, quadrotor"))) == (4, 6)


@pytest.mark.slow
@pytest.mark.parametrize("which", list(HALVES))
def test_runs_under_every_fault_in_every_layout_pass_and_leave_nothing_behind(tmp_path, which):
    """The seed's first runs (every fault, every layout: the draws' test above), in two
    halves that the suite's workers run side by side, beside the suite's own load."""
    runs = half(which)
    argv = [sys.executable, str(ROOT / "scripts" / "soak.py"), "--seed", str(SEED), "--busy", "0", "--duration", "3",
            "--out", str(tmp_path), "--only", *map(str, runs), "--scenarios", *map(str, SCENARIOS)]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, timeout=1500)
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["failures"] == [], done.stdout[-4000:]
    assert done.returncode == 0 and report["passed"] == report["runs"]
    why_not = can_mount()
    assert report["runs"] == len(runs) - (len(report["not_run"]) if why_not else 0)
    assert not report["not_run"] or why_not, report["not_run"]

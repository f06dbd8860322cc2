"""``choirbot.runner.run`` from Python: one process runs several runs, each as the
command line runs it, a Ctrl-C stops only the run it lands in, and the process is left
as it was (its environment, its signal handlers, the DDS domain given back)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from choirbot.core.scenario import load_scenario
from choirbot.errors import ScenarioError
from choirbot.runner import OptionError, RunEvent, run
from choirbot.runner.api import STOP_SIGNALS, fresh_results_folder
from choirbot.runner.isolation import domain_holders

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "choirbot_examples" / "scenarios"
BEARING, CONTAINMENT = SCENARIOS / "bearing_formation.yaml", SCENARIOS / "containment.yaml"
SHORT_SEC = 1.5  # sim seconds: every robot has moved
#: What two runs of one scenario share, whatever their machine time.
SAME = ("final_positions_m", "sim_time_s", "samples", "converged", "complete", "end_reason", "scenario", "law")


def cli_run(scenario: Path, out: Path, *options: str) -> tuple[int, dict]:
    result = subprocess.run([sys.executable, "-m", "choirbot.cli", "run", str(scenario), "--out", str(out), *options],
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert (out / "metrics.json").exists(), result.stdout + result.stderr
    return result.returncode, json.loads((out / "metrics.json").read_text())


#: A run surely not over when its Ctrl-C comes, however far the runner lags behind the
#: team (a lagging runner takes many samples at once, to the run's end): its team's
#: process stopped at t = 0.5 s for 5 s (``single``).
STOPPED_TEAM = {"stop_agent": 0, "stop_for": 5.0, "at": 0.5}


def ctrl_c_once_stopped(handled: bool) -> Callable[[RunEvent], None]:
    """A user's Ctrl-C, as the run goes: SIGINT to the runner's handlers (``handled``),
    or the KeyboardInterrupt Python's own would raise (raised here: what SIGINT does to
    a test process depends on what else ran in it)."""

    def on_event(event: RunEvent) -> None:
        if event.kind == "note" and event.message.startswith("fault injected: stopped"):
            if handled:
                signal.raise_signal(signal.SIGINT)
            else:
                raise KeyboardInterrupt

    return on_event


def domain_is_free(domain_id: int) -> bool:
    """This process no longer holds the domain's lock (another may, by now: tests run side by side)."""
    return os.getpid() not in domain_holders(domain_id)


@pytest.mark.slow
def test_runs_one_after_another_in_one_process_each_as_the_command_line_runs_it(tmp_path, monkeypatch, capfd):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)  # each run claims a domain of its own, and gives it back
    environ, handlers = dict(os.environ), {s: signal.getsignal(s) for s in STOP_SIGNALS}
    short = {"duration": SHORT_SEC, "plots": False}
    bearing = run(BEARING, out=tmp_path / "bearing", **short)
    containment = run(load_scenario(CONTAINMENT), out=tmp_path / "containment", **short)
    # Ctrl-C with the runner's own handlers (the command line's), and without (KeyboardInterrupt)
    stopped = [run(BEARING, out=tmp_path / f"stopped-{handle}", on_event=ctrl_c_once_stopped(handle),
                   handle_signals=handle, plots=False, **STOPPED_TEAM) for handle in (True, False)]  # fmt: skip
    again = run(BEARING, out=tmp_path / "again", **short)
    assert dict(os.environ) == environ
    assert {s: signal.getsignal(s) for s in STOP_SIGNALS} == handlers
    assert capfd.readouterr() == ("", "")  # a run prints nothing

    for result in stopped:
        assert result.end_reason == "interrupted (SIGINT)" and not result.complete and not result.succeeded
        assert result.metrics["samples"] > 0
    cli = {name: cli_run(path, tmp_path / f"cli-{name}", "--duration", str(SHORT_SEC), "--no-plots")
           for name, path in (("bearing", BEARING), ("containment", CONTAINMENT))}  # fmt: skip
    for result, name in ((bearing, "bearing"), (containment, "containment"), (again, "bearing")):
        code, metrics = cli[name]
        assert result.metrics == json.loads((result.folder / "metrics.json").read_text())
        assert {k: result.metrics[k] for k in SAME} == {k: metrics[k] for k in SAME}
        assert result.succeeded == (code == 0) and not result.converged  # stopped before converging, as asked
        trajectories = (result.folder / "trajectories.csv").read_bytes()
        assert trajectories == (tmp_path / f"cli-{name}" / "trajectories.csv").read_bytes()  # to the bit
        assert domain_is_free(result.metrics["ros_domain_id"])
    # each run's CPU is its own, not the process's since it began
    cpu = [r.metrics["performance"]["cpu_s"] for r in (bearing, containment, *stopped, again)]
    assert cpu[-1] < cpu[0] + cpu[1], cpu


def test_bad_input_raises_named_errors_before_anything_starts(tmp_path):
    with pytest.raises(OptionError, match=r"--tol must be positive, got 0"):
        run(BEARING, out=tmp_path / "x", tol=0)
    with pytest.raises(OptionError, match=r"unknown runner option\(s\) \['speed'\]"):
        run(BEARING, out=tmp_path / "x", speed=2)
    with pytest.raises(OptionError, match=r"--kill-agent must be an agent id in 0..3, got 9"):
        run(BEARING, out=tmp_path / "x", kill_agent=9)
    with pytest.raises(ScenarioError, match=r"no_such.yaml"):
        run(tmp_path / "no_such.yaml", out=tmp_path / "x")
    assert not (tmp_path / "x").exists()


def test_a_scenario_object_is_run_as_given_and_never_changed(tmp_path):
    from choirbot.runner.options import RunOptions
    from choirbot.runner.plan import make_plan

    scenario = load_scenario(BEARING)
    rate, safety = scenario.rate_hz, scenario.safety
    plan = make_plan(scenario, RunOptions(rate=50.0, safety="on", tol=0.02))
    assert (plan.scenario.rate_hz, plan.scenario.tolerance_m) == (50.0, 0.02) and plan.scenario.safety is not None
    assert (scenario.rate_hz, scenario.safety, scenario.tolerance_m) == (rate, safety, None)
    with pytest.raises(OptionError, match="--L and --seed change a scenario file"):
        make_plan(scenario, RunOptions(seed=3))


def test_runs_started_in_the_same_second_get_folders_of_their_own(tmp_path):
    folders = {fresh_results_folder("x", tmp_path) for _ in range(3)}
    assert len(folders) == 3 and all(f.is_dir() and not any(f.iterdir()) for f in folders)


def test_figures_are_handed_over_in_a_file_and_an_unfinished_line_is_skipped(tmp_path, monkeypatch):
    from choirbot.ros.figures import FIGURES_VARIABLE, PUBLISHED, hand_over, read_figures

    hand_over(PUBLISHED, {"/a": 1})  # no run asked: nothing is written anywhere
    monkeypatch.setenv(FIGURES_VARIABLE, str(tmp_path))
    hand_over(PUBLISHED, {"/a": 1, "/b": 2})
    hand_over(PUBLISHED, {"/c": 3})
    (tmp_path / "99.jsonl").write_text('{"kind": "published message counts", "figures": {"/d": 4}}\n{"kind": "pub')
    assert read_figures(tmp_path) == {PUBLISHED: {"/a": 1, "/b": 2, "/c": 3, "/d": 4}}


@pytest.mark.slow
def test_a_console_format_of_the_users_own_costs_the_report_nothing(tmp_path, monkeypatch):
    """Text after ``{message}`` in every process's log lines: the figures still arrive
    (they were read from the logs once)."""
    monkeypatch.setenv("RCUTILS_CONSOLE_OUTPUT_FORMAT", "[{severity}] [{name}]: {message} (at {time}) {{end}}")
    result = run(BEARING, out=tmp_path / "run", duration=SHORT_SEC, plots=False)
    performance = result.metrics["performance"]
    assert performance["guidance_rate_hz"] == pytest.approx(100.0, abs=1.0), performance
    assert performance["messages_published"] > 4 * 100 * SHORT_SEC and performance["late_steps"] == {}
    assert "(at " in (tmp_path / "run" / "logs" / "team.log").read_text()  # the format was in use


def test_a_run_that_fails_to_start_says_why_and_leaves_the_process_as_it_was(tmp_path, monkeypatch):
    """The Foxglove port is taken: the run fails before any process starts; the domain,
    the environment and the handlers are given back."""
    from choirbot.viz.foxglove_server import FoxgloveView

    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    environ, handlers = dict(os.environ), {s: signal.getsignal(s) for s in STOP_SIGNALS}
    taken = FoxgloveView(["agent_0"], port=0)
    try:
        result = run(BEARING, out=tmp_path / "run", foxglove=taken.port, handle_signals=True)
    finally:
        taken.close()
    assert result.end_reason.startswith(f"--foxglove {taken.port}: ") and not result.complete and not result.succeeded
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["end_reason"] == result.end_reason
    assert dict(os.environ) == environ and {s: signal.getsignal(s) for s in STOP_SIGNALS} == handlers
    assert domain_is_free(result.metrics["ros_domain_id"])
    assert not list((tmp_path / "run" / "logs").glob("*.log"))  # nothing was started


def test_the_command_line_prints_what_the_run_tells(capsys):
    from choirbot.cli.run import Printer

    printer = Printer()
    printer.live = False
    for kind, message, data in [
        ("note", "fault injected: killed agent_2 (SIGKILL) at t = 3.00 s", {}),
        ("progress", "t =    1.0 s   min distance  1.00 m   real-time factor 1.00", {"t": 1.0, "duration": 5.0}),
        ("warning", "warning (--keep-going): agent_5's process was killed (SIGKILL), not by the runner", {}),
        ("ended", "interrupted (SIGTERM)", {"outcome": "interrupted"}),
        ("ended", "agent_2's process exited with code 1:", {"outcome": "failed"}),
    ]:
        printer(RunEvent(kind, message, data))
    out, err = capsys.readouterr()
    assert out.splitlines() == ["fault injected: killed agent_2 (SIGKILL) at t = 3.00 s",
                                "  t =    1.0 s   min distance  1.00 m   real-time factor 1.00"]  # fmt: skip
    assert err.splitlines() == [
        "warning (--keep-going): agent_5's process was killed (SIGKILL), not by the runner",
        "interrupted (SIGTERM): stopping every process",
        "error: agent_2's process exited with code 1:",
    ]


def test_a_graph_that_leaves_agents_out_is_warned_about_before_the_run(tmp_path):
    from choirbot.runner.options import RunOptions
    from choirbot.runner.plan import make_plan

    (tmp_path / "still.py").write_text(
        "import numpy as np\nfrom choirbot.guidance import DistributedControlGuidance\n\n\n"
        "class Still(DistributedControlGuidance):\n    def evaluate_velocity(self, neigh_data):\n"
        "        return np.zeros(3)\n"
    )
    scenario = {"robot": "single_integrator", "guidance": {"class": "still:Still"},
                "initial": {"positions": [[0, 0], [2, 0], [2, 2], [0, 2]]},
                "graph": {"adjacency": [[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]}}  # fmt: skip
    (tmp_path / "apart.yaml").write_text(yaml.safe_dump(scenario))
    plan = make_plan(tmp_path / "apart.yaml", RunOptions())
    assert plan.warnings == ("warning: agent_2, agent_3 hear and tell nobody: the graph leaves them out",)
    assert make_plan(BEARING, RunOptions()).warnings == ()

"""The real runner, end to end: six robots reach the hexagon over ROS 2.

Through the command line where what it prints or how it ends the process is the point
(while the run goes on, a node of this test process checks that every agent's topics
exist with their standard types); otherwise called as a library
(:func:`choirbot.runner.run`), which is what the command line calls.
"""

import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from rclpy.node import Node

from choirbot.cli.run import fault_line
from choirbot.core.naming import agent_namespace
from choirbot.runner import RunEvent, run
from choirbot.runner.plan import FLAGSHIP

ROOT = Path(__file__).resolve().parents[1]

#: The flagship's end: sim time, convergence time and final positions. A run ends there
#: whatever the load and on every x86-64 machine with AVX2 (its processes run numpy's
#: and OpenBLAS's AVX2 kernels: choirbot.runner.kernels), so a change of code must not
#: move it. (The seed's own orchestrator ended at 12.45 s, 1 mm away, on machines whose
#: kernels were AVX-512's: ``OPENBLAS_CORETYPE=SkylakeX`` and ``NPY_DISABLE_CPU_FEATURES=""``
#: bring that end back.)
FLAGSHIP_END = (12.5, 10.5, [
    [-2.111907582963287, 1.470578289107614], [0.3841017488697979, 3.118098000627308],
    [2.853708785330483, 1.388618517863898], [3.023559018877433, -1.6246464001857646],
    [0.25801491974986346, -2.8953924820700583], [-2.374543354483747, -1.5462629369684038]])  # fmt: skip


def flagship_end(metrics: dict) -> None:
    """Fails the test unless the run ended at :data:`FLAGSHIP_END`, exactly."""
    sim_s, converged_s, positions = FLAGSHIP_END
    where = (metrics["sim_time_s"], metrics["convergence_time_s"], metrics["final_positions_m"])
    assert where == (sim_s, converged_s, positions), f"the flagship ended elsewhere: {where}"


EXPECTED_TYPES = {
    "odom": "nav_msgs/msg/Odometry",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "velocity": "choirbot_interfaces/msg/SignedVector3",  # to the controller, signed
}


@contextmanager
def orchestrator(out: Path, *options: str) -> Iterator[subprocess.Popen]:
    """run_formation.py as a child process, killed if the test leaves it running."""
    proc = subprocess.Popen(
        [sys.executable, "-u", str(ROOT / "scripts" / "run_formation.py"), "--out", str(out), *options],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def assert_nothing_left(out: Path) -> None:
    leftovers = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True).stdout.split()
    assert not leftovers, f"processes of the run still alive: {leftovers}"


def agent_topics():
    return {f"/{agent_namespace(i)}/{name}": t for i in range(6) for name, t in EXPECTED_TYPES.items()}


@pytest.mark.slow
def test_flagship_converges_and_its_topics_are_visible(tmp_path, context):
    out = tmp_path / "run"
    with orchestrator(out) as proc:
        observer = Node("observer", context=context)
        wanted = agent_topics()
        seen: dict = {}
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline and proc.poll() is None:
            seen = dict(observer.get_topic_names_and_types())
            if all(topic in seen for topic in [*wanted, "/clock"]):  # each endpoint is discovered on its own
                break
            time.sleep(0.2)
        missing = {t for t in wanted if t not in seen}
        assert not missing, f"topics not visible from another process: {sorted(missing)}"
        for topic, msg_type in wanted.items():
            assert seen[topic] == [msg_type], topic
        assert "/clock" in seen
        observer.destroy_node()
        output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output
    assert output.startswith("rigidity at the target: rank 8 of 9 (2N-3) with 9 edges: NOT infinitesimally rigid")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] and metrics["converged"]
    assert metrics["processes"] == 2  # this one, and the simulator with every agent's nodes
    assert metrics["performance"]["guidance_rate_hz"] == pytest.approx(100.0, abs=1.0)  # lockstep: every step
    assert metrics["rigidity"] == {"rank": 8, "required": 9, "edges": 9, "rigid": False}
    assert metrics["final_max_edge_error_m"] <= 0.05
    assert len(metrics["final_edge_errors_m"]) == 9
    assert metrics["min_pairwise_distance_m"] > 0.25
    assert metrics["initial_max_edge_error_m"] > 1.0
    flagship_end(metrics)
    for name in ("trajectories.csv", "plot.png", "params.yaml", "scenario.yaml", "ros_env.json"):
        assert (out / name).stat().st_size > 0, name
    plots = subprocess.run(
        [sys.executable, "-m", "choirbot.cli", "plot", str(out), "--out", str(tmp_path / "plots")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert plots.returncode == 0, plots.stderr
    for name in ("trajectories.png", "edge_errors.png", "min_distance.png", "commands.png"):
        assert (tmp_path / "plots" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    for folder in (out, tmp_path / "plots"):  # the run's video, and drawn again
        assert (folder / "animation.mp4").read_bytes()[4:8] == b"ftyp", folder
    assert_nothing_left(out)


@pytest.mark.slow
def test_rigid_hexagon_reaches_the_shape_and_the_seed_graph_is_reported_not_rigid(tmp_path):
    scenario = ROOT / "choirbot_examples" / "scenarios" / "hexagon_rigid.yaml"
    notes: list[str] = []
    result = run(scenario, out=tmp_path / "run", plots=False,
                 on_event=lambda e: notes.append(e.message) if e.kind == "note" else None)  # fmt: skip
    assert result.succeeded, result.end_reason
    assert notes[0].startswith("rigidity at the target: rank 9 of 9 (2N-3) with 10 edges: infinitesimally rigid:")
    metrics = result.metrics
    assert metrics["rigidity"]["rigid"]
    assert metrics["final_shape_error_procrustes_m"] <= 0.02


def test_invalid_scenario_fails_before_anything_starts(tmp_path):
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "run_formation.py"), "--L", "-1", "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert "hexagon.yaml: target.hexagon.side (L) must be a positive number of metres, got -1.0" in out.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("flag", ["--tol", "--duration", "--rate"])
def test_non_positive_options_are_refused(flag):
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "run_formation.py"), flag, "0"], capture_output=True, text=True
    )
    assert out.returncode == 2
    assert f"{flag} must be positive, got 0.0" in out.stderr


@pytest.mark.parametrize(
    ("ids", "named"),
    [
        ("0,6", "expose holds [6], not agent ids (0..5): no such robot"),
        ("0,x", "argument --expose: agent ids separated by commas, got '0,x'"),
    ],
)
def test_exposing_a_robot_that_is_not_there_is_refused(tmp_path, ids, named):
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_formation.py"), "--expose", ids, "--groups", "2",
                          "--out", str(tmp_path / "x")], capture_output=True, text=True, timeout=60)  # fmt: skip
    assert out.returncode == 2 and named in out.stderr, out.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("value", ["0", "-1", "fast", "inf"])
def test_rtf_is_max_or_a_positive_number(value):
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "run_formation.py"), "--rtf", value], capture_output=True, text=True
    )
    assert out.returncode == 2
    assert f"argument --rtf: must be 'max' or a positive number, got '{value}'" in out.stderr


@pytest.mark.slow
def test_sigterm_stops_every_child_and_marks_results_incomplete(tmp_path):
    out = tmp_path / "run"
    with orchestrator(out, "--no-plots") as proc:
        for line in proc.stdout:
            if " t = " in line:  # running: the first progress line
                break
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signal.SIGTERM)
        output, _ = proc.communicate(timeout=120)  # results written first
    assert proc.returncode == 1, output
    assert "interrupted (SIGTERM): stopping every process" in output, output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] is False
    assert metrics["end_reason"] == "interrupted (SIGTERM)"
    assert metrics["samples"] > 0
    assert_nothing_left(out)


@pytest.mark.slow
@pytest.mark.parametrize(("layout", "log"), [("single", "team"), ("per-agent", "agent_0")])
def test_killed_agent_neighbours_hold_and_the_others_keep_going(tmp_path, layout, log):
    out = tmp_path / "run"
    result = run(FLAGSHIP, out=out, layout=layout, kill_agent=3, at=5.0, duration=10.0, plots=False)
    assert not result.succeeded, result.end_reason  # agent 3 is gone: the hexagon cannot form
    fault = result.metrics["fault"]
    assert fault_line(fault).startswith("fault report: agent_3 killed at t = 5.0"), fault
    assert fault["killed"] == "agent_3"
    assert sorted(fault["neighbors"]) == ["agent_0", "agent_2", "agent_4"]
    for ns, report in fault["neighbors"].items():
        assert report["held"], (ns, fault)
        assert report["held_after_s"] < 0.5, (ns, fault)  # 10 control periods, plus a margin
    assert all(r["kept_going"] for r in fault["others"].values()), fault
    assert fault["killed_robot_final_speed_mps"] < 0.01  # the simulator's watchdog stopped it
    text = (out / "logs" / f"{log}.log").read_text()
    assert re.search(r"\[agent_0.guidance\]: no data from neighbours \[(\d, )*3(, \d)*\]: holding position", text), text
    assert_nothing_left(out)


class CrashAgent:
    """An ``on_event`` that kills agent ``agent``'s process (None: the team's, layout
    ``single``) with ``sig`` once the run is going (after its first commands: one lost
    before them is waited for longer), and keeps every event."""

    def __init__(self, out: Path, agent: int | None, sig: str = "KILL") -> None:
        self.out, self.agent, self.sig, self.events, self.done = out, agent, sig, [], False

    def __call__(self, event: RunEvent) -> None:
        self.events.append(event)
        if event.kind == "progress" and event.data["t"] >= 0.5 and not self.done:
            which = " .*--with-simulator" if self.agent is None else f" --id {self.agent}$"
            pattern = f"--scenario {self.out}/scenario.yaml{which}"
            pid = subprocess.run(["pgrep", "-f", "--", pattern], capture_output=True, text=True).stdout.split()
            assert len(pid) == 1, pid
            subprocess.run(["kill", f"-{self.sig}", pid[0]], check=True)
            self.done = True


@pytest.mark.slow
def test_a_crashed_agent_stops_the_run_with_its_name(tmp_path):
    out = tmp_path / "run"
    crash = CrashAgent(out, 2)
    result = run(FLAGSHIP, out=out, layout="per-agent", on_event=crash, plots=False)
    assert not result.succeeded
    (ended,) = [e for e in crash.events if e.kind == "ended"]
    assert ended.data["outcome"] == "failed" and ended.message == KILLED, ended
    metrics = result.metrics
    assert metrics["complete"] is False
    assert metrics["end_reason"] == KILLED
    assert_nothing_left(out)


KILLED = "agent_2's process was killed (SIGKILL), not by the runner"


@pytest.mark.slow
def test_a_team_process_interrupted_from_outside_is_named(tmp_path):
    out = tmp_path / "run"
    result = run(FLAGSHIP, out=out, on_event=CrashAgent(out, None, "INT"), plots=False)
    assert not result.succeeded and not result.complete
    assert result.end_reason == "the team's process was interrupted (SIGINT), not by the runner"
    assert_nothing_left(out)


@pytest.mark.slow
def test_keep_going_reports_a_crash_and_runs_on(tmp_path):
    out = tmp_path / "run"
    crash = CrashAgent(out, 5)
    result = run(FLAGSHIP, out=out, layout="per-agent", keep_going=True, duration=4.0, on_event=crash, plots=False)
    warnings = [e.message for e in crash.events if e.kind == "warning"]
    assert "warning (--keep-going): agent_5's process was killed (SIGKILL), not by the runner" in warnings, warnings
    metrics = result.metrics
    assert metrics["complete"] is True
    assert metrics["crashed"] == ["agent_5"]
    assert metrics["end_reason"] == "not converged within --duration 4 s of sim time"
    assert_nothing_left(out)

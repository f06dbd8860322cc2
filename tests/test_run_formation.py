"""The real orchestrator, end to end: six robots reach the hexagon over ROS 2.

While the run goes on, a node of this test process (same DDS domain, another
process) checks that every agent's topics exist with their standard types.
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

import numpy as np
import pytest
from rclpy.node import Node

ROOT = Path(__file__).resolve().parents[1]

#: The flagship's final positions, as the seed's own orchestrator produced them in
#: lockstep before the runner became one for every law (commit 75a9efc): a run ends
#: with the same positions, whatever the load, so the move must not change them.
FLAGSHIP_FINAL_POSITIONS = [
    [-2.112943680290493, 1.470359513408783], [0.3829661631313274, 3.118074420824172],
    [2.8521277403950562, 1.3887563507150478], [3.022434300190994, -1.6244751743462824],
    [0.25470160146191784, -2.894917157987539], [-2.3759545035163936, -1.5473743288304944],
]  # fmt: skip

EXPECTED_TYPES = {
    "odom": "nav_msgs/msg/Odometry",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "velocity": "geometry_msgs/msg/Vector3",
}


@contextmanager
def orchestrator(out: Path, *options: str) -> Iterator[subprocess.Popen]:
    """The real orchestrator as a child process, killed if the test leaves it running."""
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
    return {f"/agent_{i}/{name}": t for i in range(6) for name, t in EXPECTED_TYPES.items()}


def test_flagship_converges_and_its_topics_are_visible(tmp_path, context):
    out = tmp_path / "run"
    with orchestrator(out) as proc:
        observer = Node("observer", context=context)
        wanted = agent_topics()
        seen: dict = {}
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline and proc.poll() is None:
            seen = dict(observer.get_topic_names_and_types())
            if all(topic in seen for topic in wanted):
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
    assert metrics["sim_time_s"] == pytest.approx(12.45) and metrics["convergence_time_s"] == pytest.approx(10.45)
    # 1e-6 m: as good as the same positions, without asking another CPU for the same last bit
    np.testing.assert_allclose(metrics["final_positions_m"], FLAGSHIP_FINAL_POSITIONS, rtol=0, atol=1e-6)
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


@pytest.mark.parametrize("layout", ["per-agent", "per-node"])
def test_flagship_converges_in_other_layouts(tmp_path, layout):
    """It converges; not pinned to the one-process positions, as on a slow machine
    beside two busy loops 8 or 14 processes were seen to outlast lockstep's wall-clock
    bounds (docs/speed.md), which makes another run."""
    out = tmp_path / "run"
    with orchestrator(out, "--layout", layout) as proc:
        output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["converged"] and metrics["final_max_edge_error_m"] <= 0.05
    assert metrics["layout"] == layout
    assert metrics["processes"] == {"per-agent": 8, "per-node": 14}[layout]
    assert_nothing_left(out)


def test_rigid_hexagon_reaches_the_shape_and_the_seed_graph_is_reported_not_rigid(tmp_path):
    out = tmp_path / "run"
    scenario = ROOT / "choirbot_examples" / "scenarios" / "hexagon_rigid.yaml"
    with orchestrator(out, "--scenario", str(scenario)) as proc:
        output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output
    assert output.startswith("rigidity at the target: rank 9 of 9 (2N-3) with 10 edges: infinitesimally rigid:")
    metrics = json.loads((out / "metrics.json").read_text())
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


@pytest.mark.parametrize("value", ["0", "-1", "fast", "inf"])
def test_rtf_is_max_or_a_positive_number(value):
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "run_formation.py"), "--rtf", value], capture_output=True, text=True
    )
    assert out.returncode == 2
    assert f"argument --rtf: must be 'max' or a positive number, got '{value}'" in out.stderr


def test_sigterm_stops_every_child_and_marks_results_incomplete(tmp_path):
    out = tmp_path / "run"
    with orchestrator(out) as proc:
        for line in proc.stdout:
            if " t = " in line:  # running: the first progress line
                break
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signal.SIGTERM)
        output, _ = proc.communicate(timeout=120)  # results, plots and video written first
    assert proc.returncode == 1, output
    assert "interrupted (SIGTERM): stopping every process" in output, output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] is False
    assert metrics["end_reason"] == "interrupted (SIGTERM)"
    assert metrics["samples"] > 0
    assert_nothing_left(out)


@pytest.mark.parametrize(("layout", "log"), [("single", "team"), ("per-agent", "agent_0")])
def test_killed_agent_neighbours_hold_and_the_others_keep_going(tmp_path, layout, log):
    out = tmp_path / "run"
    with orchestrator(out, "--layout", layout, "--kill-agent", "3", "--at", "5", "--duration", "10") as proc:
        output, _ = proc.communicate(timeout=240)
    assert proc.returncode == 1, output  # agent 3 is gone: the hexagon cannot form
    assert "fault report: agent_3 killed at t = 5.0" in output, output
    fault = json.loads((out / "metrics.json").read_text())["fault"]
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


def test_a_crashed_agent_stops_the_run_with_its_name(tmp_path):
    out = tmp_path / "run"
    with orchestrator(out, "--layout", "per-agent") as proc:
        for line in proc.stdout:
            if " t = " in line:
                break
        pid = subprocess.run(
            ["pgrep", "-f", "--", f"--id 2 --ros-args --params-file {out}"], capture_output=True, text=True
        ).stdout.split()
        assert len(pid) == 1, pid
        subprocess.run(["kill", "-9", pid[0]], check=True)
        output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 1
    assert "error: agent_2 exited with code -9" in output, output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] is False
    assert metrics["end_reason"].startswith("agent_2 exited with code -9")
    assert_nothing_left(out)


def test_keep_going_reports_a_crash_and_runs_on(tmp_path):
    out = tmp_path / "run"
    with orchestrator(out, "--layout", "per-agent", "--keep-going", "--duration", "4") as proc:
        for line in proc.stdout:
            if " t = " in line:
                break
        pid = subprocess.run(
            ["pgrep", "-f", "--", f"--id 5 --ros-args --params-file {out}"], capture_output=True, text=True
        )
        subprocess.run(["kill", "-9", pid.stdout.split()[0]], check=True)
        output, _ = proc.communicate(timeout=60)
    assert "warning (--keep-going): agent_5 exited with code -9" in output, output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] is True
    assert metrics["crashed"] == ["agent_5"]
    assert metrics["end_reason"] == "not converged within --duration 4 s of sim time"
    assert_nothing_left(out)

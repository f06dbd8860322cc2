"""A rehearsal of a real deployment (``--rehearsal``): real-time simulator of real
TurtleBot3s, agents on timers in processes of their own, motion capture as their pose
source, a watchdog on every robot. Judged by the runner from the motion-capture
topics, and watched from this process as a ROS 2 user's tools would."""

import json
import time

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from test_run_formation import assert_nothing_left, orchestrator
from tf2_msgs.msg import TFMessage

from choirbot.core.naming import agent_namespace
from choirbot.core.recording import STATE_COLUMNS
from choirbot.runner import run
from choirbot.runner.plan import FLAGSHIP

NAMESPACES = [agent_namespace(i) for i in range(6)]


@pytest.mark.slow
def test_the_hexagon_converges_in_a_rehearsal_with_real_robots_interfaces(tmp_path, context):
    out = tmp_path / "run"
    frames: set[tuple[str, str]] = set()
    with orchestrator(out, "--rehearsal") as proc:
        observer = Node("observer", context=context)
        observer.create_subscription(
            TFMessage, "/tf", lambda m: frames.update((t.header.frame_id, t.child_frame_id) for t in m.transforms), 10
        )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(observer)
        seen: dict = {}
        wanted = [f"/{ns}/{topic}" for ns in NAMESPACES for topic in ("cmd_vel", "cmd_vel_agent")]
        wanted += [f"/vrpn_mocap/{ns}/pose" for ns in NAMESPACES]
        deadline = time.monotonic() + 120.0
        # until every frame is on /tf and every command topic in this observer's graph
        # (on a loaded machine an outside observer discovers them late: issue 30's)
        while (
            time.monotonic() < deadline
            and proc.poll() is None
            and not (len(frames) == len(NAMESPACES) and all(topic in seen for topic in wanted))
        ):
            executor.spin_once(timeout_sec=0.1)
            if len(frames) == len(NAMESPACES):
                seen = dict(observer.get_topic_names_and_types())
        executor.shutdown(timeout_sec=0)
        observer.destroy_node()
        output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output
    assert frames == {(f"{ns}/odom", f"{ns}/base_footprint") for ns in NAMESPACES}
    for ns in NAMESPACES:
        assert seen[f"/{ns}/cmd_vel"] == ["geometry_msgs/msg/TwistStamped"], ns  # the watchdog's, as the robot takes it
        assert seen[f"/{ns}/cmd_vel_agent"] == ["choirbot_interfaces/msg/SignedTwist"], ns  # the agent's, signed
        assert seen[f"/vrpn_mocap/{ns}/pose"] == ["geometry_msgs/msg/PoseStamped"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["converged"] and metrics["final_max_edge_error_m"] <= 0.05
    assert metrics["rehearsal"]["judged_from"] == "/vrpn_mocap/<ns>/pose"
    assert metrics["layout"] == "per-agent" and metrics["processes"] == 8
    assert sorted(metrics["rehearsal"]["watchdogs"]) == NAMESPACES
    assert all(w["forwarded"] > 50 for w in metrics["rehearsal"]["watchdogs"].values())
    assert_nothing_left(out)


@pytest.mark.slow
def test_a_killed_agent_s_robot_is_stopped_by_its_watchdog(tmp_path):
    out = tmp_path / "run"
    notes: list[str] = []
    result = run(FLAGSHIP, out=out, rehearsal=True, kill_agent=2, at=3.0, duration=6.0, plots=False,
                 on_event=lambda e: notes.append(e.message) if e.kind == "note" else None)  # fmt: skip
    assert any(n.startswith("fault injected: killed agent_2 (SIGKILL)") for n in notes), notes
    metrics = result.metrics
    fault = metrics["fault"]
    samples = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1)
    at = 1 + 2 * len(STATE_COLUMNS)  # agent_2's x, y
    times, xy = samples[:, 0] - samples[0, 0], samples[:, at : at + 2]
    before = (times >= fault["at_s"] - 0.5) & (times <= fault["at_s"])
    moved = np.linalg.norm(xy[before][-1] - xy[before][0]) / np.ptp(times[before])
    assert moved > 0.02, f"agent_2's robot was not moving when its agent was killed ({moved:.3f} m/s)"
    assert fault["killed_robot_at_rest_after_s"] is not None, fault
    assert fault["killed_robot_at_rest_after_s"] <= 0.5, fault
    assert metrics["rehearsal"]["watchdogs"]["agent_2"]["stops"] >= 1
    assert times[-1] > 5.0
    assert_nothing_left(out)

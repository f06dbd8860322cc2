"""Team traffic that cannot be forged, on whole runs: a rogue process on the run's
domain under agent 2's id changes nothing (to the last bit) and every message of its is
counted by reason; an agent without the team's key is not heard."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from choirbot.core import auth
from choirbot.core.naming import agent_namespace
from choirbot.runner import run

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "choirbot_examples" / "scenarios"
#: Of each kind, what the rogue sends once the run is under way.
EACH = 20

pytestmark = pytest.mark.slow

#: A participant on the run's domain that is not of the team. On each of agent 2's
#: topics that can move a robot (its neighbour data, its guidance's velocity to its
#: controller, its controller's command to its robot's watchdog) it listens to the
#: team's signed messages, then sends under agent 2's name EACH of: an unsigned message
#: (plausible), a copy of the latest signed one with a value changed (its tag kept), and
#: the first signed one again; then waits until the readers have them.
ROGUE = f"""
import struct, sys, time
import rclpy
from choirbot_interfaces.msg import NeighborData, SignedTwist, SignedVector3
from choirbot.communicator import QOS
from choirbot.ros.cdr import read_neighbor_data
from choirbot.ros.signed import QOS as COMMAND_QOS

rclpy.init()
node = rclpy.create_node("rogue")
unsigned_twist = SignedTwist()
unsigned_twist.twist.linear.x, unsigned_twist.twist.angular.z = 0.2, 1.0
links = {{  # topic: type, QoS, readers besides the rogue, an unsigned message from the latest signed one
    "/agent_2/communicator": (NeighborData, QOS, 3,  # agent 2's out-neighbours 1, 3, 5
        lambda latest: NeighborData(sender=2, round=read_neighbor_data(latest)[2] + 1, payload=[40.0, 40.0, 0.0])),
    "/agent_2/velocity": (SignedVector3, COMMAND_QOS, 1, lambda latest: SignedVector3(x=0.5, y=0.5)),
    "/agent_2/cmd_vel_agent": (SignedTwist, COMMAND_QOS, 1, lambda latest: unsigned_twist),
}}
heard, pubs = {{}}, {{}}
for topic, (kind, qos, _, _) in links.items():
    heard[topic] = []
    keep = lambda data, h=heard[topic]: data[-32:] != bytes(32) and h.append(data)  # not its own unsigned ones
    node.create_subscription(kind, topic, keep, qos, raw=True)
    pubs[topic] = node.create_publisher(kind, topic, qos)
print("listening", flush=True)
deadline = time.monotonic() + 60
while any(len(heard[t]) < 20 or pubs[t].get_subscription_count() < links[t][2] + 1 for t in links):
    rclpy.spin_once(node, timeout_sec=0.01)
    if time.monotonic() > deadline:
        sys.exit("never heard the run")
for _ in range({EACH}):
    rclpy.spin_once(node, timeout_sec=0)
    for topic, (_, _, _, unsigned) in links.items():
        latest = heard[topic][-1]
        pubs[topic].publish(unsigned(latest))
        altered = bytearray(latest)
        altered[-48:-40] = struct.pack("<d", 40.0)  # the last value before the trailer
        pubs[topic].publish(bytes(altered))
        pubs[topic].publish(heard[topic][0])
    time.sleep(0.005)
print("sent", flush=True)
for pub in pubs.values():
    pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
time.sleep(float(sys.argv[1]))
"""


def test_a_rogue_under_agent_2s_id_changes_nothing_and_is_counted_by_reason(tmp_path):
    scenario = tmp_path / "hexagon.yaml"  # the flagship, with a watchdog on each robot
    scenario.write_text((SCENARIOS / "hexagon.yaml").read_text() + "\nwatchdog: {timeout_s: 5.0}\n")
    alone = run(scenario, out=tmp_path / "alone", plots=False, auth=False, duration=6)  # unsigned
    assert alone.complete, alone.end_reason
    assert alone.metrics["team_traffic"] == {
        "authenticated": False, "rejected": {}, "rejected_commands": {}, "rejected_by_reason": {}
    }  # fmt: skip
    rogue = subprocess.Popen([sys.executable, "-c", ROGUE, "30"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True)  # fmt: skip
    try:
        assert rogue.stdout.readline().strip() == "listening"
        attacked = run(scenario, out=tmp_path / "attacked", plots=False, duration=6)
        rogue.kill()
        output = rogue.communicate(timeout=30)[0]
    finally:
        rogue.kill()
    assert "sent" in output, output  # the rogue had its say while the run went on
    assert attacked.complete, attacked.end_reason
    assert attacked.metrics["final_positions_m"] == alone.metrics["final_positions_m"]  # to the last bit
    assert attacked.metrics["final_max_edge_error_m"] == alone.metrics["final_max_edge_error_m"]
    traffic = attacked.metrics["team_traffic"]
    each = {auth.UNSIGNED_REASON: EACH, auth.FORGED: EACH, auth.REPLAYED: EACH}
    assert traffic["rejected"] == {agent_namespace(k): {"agent_2": each} for k in (1, 3, 5)}, traffic
    assert traffic["rejected_commands"] == {"/agent_2/cmd_vel_agent": each, "/agent_2/velocity": each}, traffic
    assert traffic["rejected_by_reason"] == {reason: 5 * n for reason, n in each.items()}
    assert traffic["authenticated"] and auth.key_folders_of(os.getpid()) == []  # the run's key removed


def test_an_agent_without_the_teams_key_is_not_heard(tmp_path, monkeypatch):
    """Agents started on their own, as on other machines: 0-2 with the team's key file,
    3 without it. Agent 3's neighbours drop its data as unsigned, and wait for it in vain."""
    key = auth.new_key_file()
    secret = key.read_text().strip()
    monkeypatch.setenv(auth.KEY_FILE_VARIABLE, str(key))
    scenario = SCENARIOS / "bearing_formation.yaml"
    argv = [sys.executable, "-m", "choirbot.runner.agents", "--scenario", str(scenario)]
    keyless = {k: v for k, v in os.environ.items() if k != auth.KEY_FILE_VARIABLE}
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("team", "keyless")}
    agents = [
        subprocess.Popen([*argv, "--id", "0", "--id", "1", "--id", "2"], stdout=logs["team"], stderr=subprocess.STDOUT),
        subprocess.Popen([*argv, "--id", "3"], stdout=logs["keyless"], stderr=subprocess.STDOUT, env=keyless),
    ]
    try:
        result = run(scenario, out=tmp_path / "run", external_agents=True, duration=2.0, plots=False)
        for agent in agents:
            agent.wait(timeout=30)
    finally:
        for agent in agents:
            agent.kill()
        for log in logs.values():
            log.close()
        auth.remove_key_file(key)
    team = (tmp_path / "team.log").read_text()
    assert "dropped data on /agent_3/communicator: unsigned" in team, team[-3000:]
    assert "dropped data on /agent_0/communicator" not in team and "dropped data on /agent_1/communicator" not in team
    assert result.complete and not result.converged, result.end_reason
    files = [path for path in (tmp_path / "run").rglob("*") if path.is_file()]
    assert files and not any(secret in path.read_text(errors="replace") for path in files)  # never written down

"""Team traffic that cannot be forged, on whole runs: a rogue process on the run's
domain under agent 2's id changes nothing (to the last bit) and every message of its is
counted by reason; an agent without the team's key is not heard."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from choirbot.core import auth
from choirbot.runner import run

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "choirbot_examples" / "scenarios"
#: Of each kind, what the rogue sends once the run is under way.
EACH = 20

pytestmark = pytest.mark.slow

#: A participant on the run's domain that is not of the team: it listens to agent 2's
#: signed messages (and its own altered copies of them), then sends on agent 2's topic,
#: under its id, EACH of: unsigned data (plausible, at the round it heard last), a copy
#: of the latest signed message with its payload changed (its tag kept), and agent 2's
#: own first message again; then waits until the readers have them.
ROGUE = f"""
import struct, sys, time
import rclpy
from choirbot_interfaces.msg import NeighborData
from choirbot.communicator import QOS
from choirbot.ros.cdr import read_neighbor_data

rclpy.init()
node = rclpy.create_node("rogue")
heard = []
signed = lambda data: data[-32:] != bytes(32) and heard.append(data)  # not its own unsigned ones
node.create_subscription(NeighborData, "/agent_2/communicator", signed, QOS, raw=True)
pub = node.create_publisher(NeighborData, "/agent_2/communicator", QOS)
print("listening", flush=True)
deadline = time.monotonic() + 60
while len(heard) < 20 or pub.get_subscription_count() < 4:  # agent 2's out-neighbours 1, 3, 5, and this one
    rclpy.spin_once(node, timeout_sec=0.01)
    if time.monotonic() > deadline:
        sys.exit("never heard the run")
for _ in range({EACH}):
    rclpy.spin_once(node, timeout_sec=0)
    latest = heard[-1]
    _, _, round_number, _, _ = read_neighbor_data(latest)
    pub.publish(NeighborData(sender=2, round=round_number + 1, payload=[40.0, 40.0, 0.0]))
    altered = bytearray(latest)
    altered[-48:-40] = struct.pack("<d", 40.0)  # the payload's last value
    pub.publish(bytes(altered))
    pub.publish(heard[0])
    time.sleep(0.005)
print("sent", flush=True)
pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
time.sleep(float(sys.argv[1]))
"""


def test_a_rogue_under_agent_2s_id_changes_nothing_and_is_counted_by_reason(tmp_path):
    keys = set(Path(tempfile.gettempdir()).glob("choirbot-key-*"))
    alone = run(SCENARIOS / "hexagon.yaml", out=tmp_path / "alone", plots=False, auth=False, duration=6)  # unsigned
    assert alone.complete, alone.end_reason
    assert alone.metrics["team_traffic"] == {"authenticated": False, "rejected": {}, "rejected_by_reason": {}}
    rogue = subprocess.Popen([sys.executable, "-c", ROGUE, "30"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True)  # fmt: skip
    try:
        assert rogue.stdout.readline().strip() == "listening"
        attacked = run(SCENARIOS / "hexagon.yaml", out=tmp_path / "attacked", plots=False, duration=6)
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
    assert traffic["rejected"] == {f"agent_{k}": {"agent_2": each} for k in (1, 3, 5)}, traffic
    assert traffic["rejected_by_reason"] == {reason: 3 * n for reason, n in each.items()}
    assert traffic["authenticated"] and set(Path(tempfile.gettempdir()).glob("choirbot-key-*")) == keys  # removed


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

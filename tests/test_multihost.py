"""Agents on three hosts (Linux network namespaces joined by a bridge) find each other over DDS.

Host A runs the runner with the simulator (``--external-agents``); agents 0-2 run
on B and 3-5 on C, each started from the scenario file as a user would on a real
machine. Discovery by multicast, each host's agents a group (``--in-memory``: in memory
inside a host, over DDS across), and by ``ROS_STATIC_PEERS`` where multicast is blocked.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import netns_hosts
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "choirbot_examples" / "scenarios" / "hexagon.yaml"
WHY_NOT = netns_hosts.cannot_create_namespaces()


#: A run here takes 15 s alone, 45 s beside two busy loops. One full suite once saw a
#: run hang after its end (the simulator and the agents had ended, no metrics written):
#: the runner now closes its own DDS participant before any of its team goes down, the
#: agents it told leave after it, and it closes within a deadline
#: (choirbot.runner.monitor.CLOSE_DEADLINE_SEC).
ORCHESTRATOR_TIMEOUT_S = 150


def native_stacks(pid: int) -> str:
    """Every thread's native stack in process ``pid`` (gdb's), or why there are none:
    a runner whose DDS has stalled (seen twice: it heard nothing more while its
    simulator stepped on) shows where Fast DDS's threads wait."""
    if shutil.which("gdb") is None:
        return "\n(no gdb: no native stacks)"
    argv = ["gdb", "-p", str(pid), "-batch", "-ex", "thread apply all bt 12"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    frames = [line for line in done.stdout.splitlines() if line.startswith(("#", "Thread"))]
    return "\nnative stacks (gdb):\n" + "\n".join(frames)


@pytest.mark.slow
@pytest.mark.skipif(bool(WHY_NOT), reason=WHY_NOT)
@pytest.mark.parametrize("discovery", ["multicast", "static-peers"])
def test_three_hosts_converge_and_leave_nothing_behind(tmp_path, discovery):
    block = discovery == "static-peers"
    grouped = ["--in-memory"] if discovery == "multicast" else []  # each host's agents a group
    with netns_hosts.hosts(["A", "B", "C"], block_multicast=block) as net:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
        if block:
            env["ROS_STATIC_PEERS"] = ";".join(address for _, address in net.values())
        agents = []
        for host, ids in (("B", (0, 1, 2)), ("C", (3, 4, 5))):
            argv = [sys.executable, "-m", "choirbot.runner.agents", "--scenario", str(SCENARIO)]
            argv += [arg for i in ids for arg in ("--id", str(i))] + grouped
            log = open(tmp_path / f"agents_{host}.log", "w")
            agents.append((subprocess.Popen(["ip", "netns", "exec", net[host][0], *argv], stdout=log,
                                            stderr=subprocess.STDOUT, env=env), log))  # fmt: skip
        out = tmp_path / "run"
        orchestrator = [sys.executable, str(ROOT / "scripts" / "run_formation.py"), "--external-agents", "--no-plots"]
        orchestrator += ["--groups", "2"] if grouped else []  # which agents hear each other in memory
        result = subprocess.Popen(["ip", "netns", "exec", net["A"][0], *orchestrator, "--out", str(out)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env={**env, "PYTHONFAULTHANDLER": "1"})  # fmt: skip
        try:
            result.stdout, result.stderr = result.communicate(timeout=ORCHESTRATOR_TIMEOUT_S)
        except subprocess.TimeoutExpired:  # where it hangs: every thread's stack, Fast DDS's too, then Python's
            native = native_stacks(result.pid)
            result.send_signal(signal.SIGABRT)  # faulthandler's
            result.stdout, result.stderr = result.communicate(timeout=20)
            result.stderr += native
        for proc, log in agents:  # they end with their run (choirbot.ros.run_end)
            try:
                proc.wait(timeout=20)
            finally:
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
                    proc.wait(timeout=20)
                log.close()
        left = netns_hosts.leftover_pids([ns for ns, _ in net.values()])
    assert result.returncode == 0, result.stdout + result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["converged"] and metrics["final_max_edge_error_m"] <= 0.05
    assert not left, f"processes left in the hosts: {left}"
    assert all(proc.returncode == 0 for proc, _ in agents), [proc.returncode for proc, _ in agents]
    if grouped:  # each host's exchange node there, with its agents'
        assert all("local_exchange_" in (tmp_path / f"agents_{host}.log").read_text() for host in "BC")
    remaining = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert f"cb{os.getpid() % 10000:04d}" not in remaining

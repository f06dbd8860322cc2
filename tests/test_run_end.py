"""Agents started on their own (``choirbot_agent``, as on other machines) end when their
run ends, with an exit code that says how it ended, or when its runner is gone."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import spin_until
from rclpy.duration import Duration
from rclpy.node import Node

from choirbot.ros import run_end
from choirbot.ros.qos import LIVELINESS_LEASE_SEC
from choirbot.ros.run_end import QOS, RUN_END_TOPIC, RunEndListener, run_end_message
from choirbot.ros.spin import STOP_DEADLINE_SEC
from choirbot.runner import run

SCENARIO = Path(__file__).resolve().parents[1] / "choirbot_examples" / "scenarios" / "bearing_formation.yaml"


def test_the_listener_hears_the_end_and_tells_a_runner_gone_without_a_word(context, executor, monkeypatch):
    from std_msgs.msg import String

    monkeypatch.setattr(run_end, "GONE_SEC", 0.5)
    runner, agent = Node("runner", context=context), Node("agent", context=context)
    for node in (runner, agent):
        executor.add_node(node)
    listener = RunEndListener(agent)
    publisher = runner.create_publisher(String, RUN_END_TOPIC, QOS)
    publisher.publish(run_end_message(False, "not converged within --duration 2 s of sim time"))
    spin_until(executor, lambda: listener.ended is not None, 10.0, "the run's end")
    assert listener.ended == (1, "not converged within --duration 2 s of sim time")

    runner.destroy_publisher(publisher)
    gone = RunEndListener(agent)  # a runner killed before it could say anything
    silent = runner.create_publisher(String, RUN_END_TOPIC, QOS)
    spin_until(executor, lambda: gone._seen_at is not None, 10.0, "the runner's publisher")
    runner.destroy_publisher(silent)
    spin_until(executor, lambda: gone.ended is not None, 10.0, "the runner to be missed")
    assert gone.ended[0] == 1 and "left without a word" in gone.ended[1]
    for node in (runner, agent):
        node.destroy_node()


#: A host of one idle node, as an agent host: it ends with its run.
IDLE_HOST = """
import sys
from rclpy.duration import Duration
from rclpy.node import Node
from choirbot.ros.spin import run_nodes
sys.exit(run_nodes([lambda: Node("idle")], until_run_ends=True))
"""


def test_a_host_told_the_run_s_end_leaves_after_the_runner(context, executor, tmp_path):
    """Fast DDS 2.14 can deadlock a participant that hears another's writers go
    (eProsima/Fast-DDS#6502): the runner closes its participant once it has told, and
    the agents it told go only after it."""
    from std_msgs.msg import String

    host = subprocess.Popen([sys.executable, "-c", IDLE_HOST], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)  # fmt: skip
    runner = Node("runner", context=context)
    executor.add_node(runner)
    try:
        publisher = runner.create_publisher(String, RUN_END_TOPIC, QOS)
        spin_until(executor, lambda: publisher.get_subscription_count() > 0, 30.0, "the host's listener")
        publisher.publish(run_end_message(True, "converged"))
        assert publisher.wait_for_all_acked(Duration(seconds=10.0))
        time.sleep(1.5)
        assert host.poll() is None  # told, and waiting for the runner to go
        runner.destroy_node()
        left = time.monotonic()
        assert host.wait(timeout=run_end.RUNNER_LEAVES_SEC + 10) == 0
        assert time.monotonic() - left < run_end.RUNNER_LEAVES_SEC - 1.0  # by the runner gone, not the bound
    finally:
        if host.poll() is None:
            host.kill()
        host.wait()


@pytest.mark.slow
def test_agents_started_elsewhere_end_with_their_run(tmp_path):
    agents = []
    for i in (0, 1):
        argv = [sys.executable, "-m", "choirbot.runner.agents", "--scenario", str(SCENARIO)]
        log = open(tmp_path / f"agents{i}.log", "w")
        agents.append(
            subprocess.Popen([*argv, "--id", str(i), "--id", str(i + 2)], stdout=log, stderr=subprocess.STDOUT)
        )
    try:
        result = run(SCENARIO, out=tmp_path / "run", external_agents=True, duration=1.0, plots=False)
        assert result.complete and not result.succeeded, result.end_reason  # stopped before converging
        ended = time.monotonic()
        codes = [agent.wait(timeout=30) for agent in agents]
        assert time.monotonic() - ended < 10.0
    finally:
        for agent in agents:
            if agent.poll() is None:
                agent.kill()
    assert codes == [1, 1], [(tmp_path / f"agents{i}.log").read_text()[-2000:] for i in (0, 1)]
    assert (
        "the run ended (not converged within --duration 1 s of sim time): stopping"
        in (tmp_path / "agents0.log").read_text()
    )


@pytest.mark.slow
def test_agents_started_elsewhere_end_soon_after_their_runner_is_killed(tmp_path):
    """A runner killed with SIGKILL says nothing, and its participant's end reaches
    nobody (discovery would keep it for its 20 s lease): its publisher's DDS liveliness
    lapses after 1 s, and the agents end ``GONE_SEC`` later (checked each second), their
    going down bounded by its own deadline (6-7 s in all, idle; 11.3 s once in a loaded
    suite, past the 11 s this bound was before it counted the deadline)."""
    argv = [sys.executable, "-m", "choirbot.runner.agents", "--scenario", str(SCENARIO)]
    log = open(tmp_path / "agents.log", "w")
    agents = subprocess.Popen([*argv, *(a for i in range(4) for a in ("--id", str(i)))], stdout=log,
                              stderr=subprocess.STDOUT)  # fmt: skip
    cli = [sys.executable, "-u", "-m", "choirbot.cli", "run", str(SCENARIO), "--external-agents", "--no-plots"]
    runner = subprocess.Popen([*cli, "--out", str(tmp_path / "run")], stdout=subprocess.PIPE, text=True)
    try:
        for line in runner.stdout:
            if "agents up after" in line:
                break
        time.sleep(0.5)
        runner.kill()
        runner.wait()
        killed = time.monotonic()
        code = agents.wait(timeout=60)
        assert time.monotonic() - killed < LIVELINESS_LEASE_SEC + run_end.GONE_SEC + 1.0 + STOP_DEADLINE_SEC
    finally:
        for proc in (agents, runner):
            if proc.poll() is None:
                proc.kill()
        log.close()
    assert code == 1 and "left without a word" in (tmp_path / "agents.log").read_text()

"""Nothing hangs and nothing is left: a process that cannot go down ends by its
deadline with its stacks in its log; a child whose runner died before it could be told
ends at once; a killed runner's team key goes with the next run; results are written
whole or not at all."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from choirbot.core.auth import new_key_file, remove_key_file, remove_stale_key_files
from choirbot.ros.spin import STOP_DEADLINE_SEC
from choirbot.runner.monitor import CLOSE_DEADLINE_SEC, STUCK_GRACE_SEC
from choirbot.runner.options import OptionError, RunOptions
from choirbot.runner.plan import FLAGSHIP
from choirbot.runner.processes import ProcessGroup
from choirbot.runner.results import ResultsError, write_atomically, write_metrics
from choirbot.soak.execute import run_processes

#: A node whose robot never stops: its process would never go down.
STUCK_NODE = textwrap.dedent("""
    import sys, time
    from rclpy.node import Node
    from choirbot.ros.spin import run_nodes

    class Stuck(Node):
        def __init__(self):
            super().__init__("stuck")
            print("up", flush=True)

        def stop_robot(self):
            time.sleep(1000)

    sys.exit(run_nodes([Stuck]))
""")


@pytest.mark.slow
def test_a_process_that_cannot_go_down_ends_by_its_deadline_with_every_threads_stack(tmp_path):
    script = tmp_path / "stuck.py"
    script.write_text(STUCK_NODE)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "up\n"
    proc.send_signal(signal.SIGINT)
    start = time.monotonic()
    _, err = proc.communicate(timeout=STOP_DEADLINE_SEC + 20)
    assert proc.returncode == 1 and STOP_DEADLINE_SEC - 1 < time.monotonic() - start < STOP_DEADLINE_SEC + 10
    assert "Timeout" in err and "in stop_robot" in err, err  # faulthandler's dump, the stuck frame in it


#: The runner's command line, its node's destroy stuck in a call that holds the GIL, as
#: rclpy's calls into a deadlocked Fast DDS participant do (eProsima/Fast-DDS#6502).
STUCK_RUNNER = textwrap.dedent("""
    import ctypes, sys
    import choirbot.runner.monitor as monitor
    from choirbot.cli import main

    monitor.TeamMonitor.destroy_node = lambda self: ctypes.PyDLL(None).sleep(600)
    sys.exit(main(sys.argv[1:]))
""")


@pytest.mark.slow
def test_a_runner_whose_dds_teardown_is_stuck_holding_the_gil_ends_by_its_deadline_leaving_nothing(tmp_path):
    script, out = tmp_path / "stuck_runner.py", tmp_path / "run"
    script.write_text(STUCK_RUNNER)
    argv = [sys.executable, "-u", str(script), "run", str(FLAGSHIP), "--out", str(out), "--no-plots",
            "--duration", "1"]  # fmt: skip
    runner = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in runner.stdout:
        if line.startswith("ran the whole") or "not converged" in line:
            break
    start = time.monotonic()
    runner.communicate(timeout=CLOSE_DEADLINE_SEC + STUCK_GRACE_SEC + 30)
    assert runner.returncode == 1 and time.monotonic() - start < CLOSE_DEADLINE_SEC + STUCK_GRACE_SEC + 10
    stacks = (out / "logs" / "runner-stacks.txt").read_text()
    assert "Timeout" in stacks and "in <lambda>" in stacks and "in close" in stacks, stacks
    deadline = time.monotonic() + STOP_DEADLINE_SEC + 10  # the team, up still, dies with its runner
    while run_processes(out) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert run_processes(out) == []


def test_only_a_process_the_runner_did_not_start_watches_for_the_runner_gone(tmp_path):
    """The runner's children die with it (the kernel's parent-death signal): they do not
    guess its death from its liveliness, which under load lapsed while it was alive."""
    check = [sys.executable, "-c", "from choirbot.ros.run_end import dies_with_its_parent as d; print(d())"]
    # started by hand (a fork clears the parent-death signal: never inherited)
    assert subprocess.run(check, capture_output=True, text=True, check=True).stdout == "False\n"
    group = ProcessGroup(tmp_path, dict(os.environ))
    child = group.start("child", check)
    child.process.wait(timeout=30)
    group.stop([child])
    assert child.log_path.read_text() == "True\n"


def test_a_child_whose_runner_died_before_it_was_told_ends_at_once(tmp_path):
    """The parent-death signal is asked for in the child, after the fork: a runner
    killed in between has no one to tell the kernel to signal, so the child checks."""
    code = textwrap.dedent(f"""
        import os, subprocess, sys, time
        from choirbot.runner.processes import die_with_parent
        pid = os.fork()
        if pid == 0:
            time.sleep(0.5)  # the parent is gone by now: as if it died between fork and prctl
            die_with_parent(parent={os.getpid()})
            open({str(tmp_path / "survived")!r}, "w").close()
            os._exit(0)
        os._exit(0)
    """)
    subprocess.run([sys.executable, "-c", code], check=True, timeout=30)
    time.sleep(1.5)
    assert not (tmp_path / "survived").exists()


def test_a_killed_makers_key_is_removed_by_the_next_and_a_live_ones_kept():
    holder = subprocess.Popen([sys.executable, "-c", "from choirbot.core.auth import new_key_file; import time; "
                               "print(new_key_file(), flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)  # fmt: skip
    killed = Path(holder.stdout.readline().strip())
    mine = new_key_file()
    try:
        assert remove_stale_key_files() == [] and killed.exists()  # both in use
        holder.kill()
        holder.wait()
        assert remove_stale_key_files() == [killed.parent] and not killed.parent.exists()
        assert mine.exists()
    finally:
        remove_key_file(mine)
    assert not mine.parent.exists()


def test_results_are_written_whole_or_not_at_all(tmp_path):
    path = write_metrics(tmp_path, {"complete": True})
    assert json.loads(path.read_text()) == {"complete": True}
    blocked = tmp_path / "blocked"
    blocked.mkdir()
    (blocked / f".metrics.json.{os.getpid()}.part").mkdir()  # the write's temporary file cannot be made
    (blocked / "metrics.json").write_text('{"old": 1}\n')
    with pytest.raises(ResultsError, match=r"cannot write the results in .*blocked.*metrics\.json.*: Is a directory"):
        write_atomically(blocked / "metrics.json", "{}")
    assert (blocked / "metrics.json").read_text() == '{"old": 1}\n'  # untouched


@pytest.mark.parametrize(
    ("options", "named"),
    [
        ({"kill_agent": 1, "stop_agent": 2}, "one fault a run: --kill-agent and --stop-agent were given"),
        ({"stop_agent": 1, "kill_simulator": True}, "one fault a run: --stop-agent and --kill-simulator"),
        ({"stop_agent": 1, "stop_for": 11.0}, "--stop-for must be at most 10 s"),
        ({"stop_agent": 1, "stop_for": 0}, "--stop-for must be positive"),
        ({"kill_simulator": "yes"}, "kill_simulator must be True or False"),
        ({"kill_simulator": True, "external_agents": True}, "--kill-simulator needs agents this run starts"),
    ],
)
def test_faults_that_cannot_be_run_are_named(options, named):
    with pytest.raises(OptionError, match=named):
        RunOptions(**options)


@pytest.mark.slow
def test_a_runner_killed_while_its_team_is_stopped_leaves_nothing_behind(tmp_path):
    """SIGKILL to the runner while the team's process is stopped (``--stop-agent`` in
    ``single``): its death's SIGTERM waits in the stopped process, so the stop's resumer,
    a process of its own, resumes it in its time; it then goes down."""
    out = tmp_path / "run"
    argv = [sys.executable, "-u", "-m", "choirbot.cli", "run", str(FLAGSHIP), "--out", str(out), "--no-plots",
            "--stop-agent", "0", "--stop-for", "3", "--at", "0.5"]  # fmt: skip
    runner = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in runner.stdout:
        if line.startswith("fault injected: stopped team"):
            break
    runner.kill()
    runner.wait()
    deadline = time.monotonic() + 3 + STOP_DEADLINE_SEC + 10
    while run_processes(out) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert run_processes(out) == [], "the stopped team outlived its killed runner"


@pytest.mark.slow
def test_the_runner_s_participant_is_closed_before_any_process_of_the_team_goes_down(tmp_path, monkeypatch):
    """A participant that hears a writer of another go can deadlock in Fast DDS 2.14
    (eProsima/Fast-DDS#6502; a library run hung so at its end): the runner's hears none."""
    from choirbot.runner import run
    from choirbot.runner.monitor import MonitorLink
    from choirbot.runner.supervisor import Supervisor

    order = []
    close, stop_team = MonitorLink.close, Supervisor.stop_team

    def closing(link, *args):
        closed = close(link, *args)
        order.append(("runner closed", closed, link.context.ok()))
        return closed

    monkeypatch.setattr(MonitorLink, "close", closing)
    monkeypatch.setattr(Supervisor, "stop_team", lambda sup: (order.append(("team stopped", sup.simulator_alive)),
                                                               stop_team(sup)))  # fmt: skip
    result = run(FLAGSHIP, out=tmp_path / "run", duration=1.0, plots=False)
    assert result.complete
    assert order == [("runner closed", True, False), ("team stopped", True)]

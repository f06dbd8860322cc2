"""Child process handling: a child that ignores SIGINT and SIGTERM still goes."""

import sys
import time

from choirbot.runner.processes import ProcessGroup

STUBBORN = (
    "import signal, time; [signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)]; "
    "print('ready', flush=True); time.sleep(60)"
)


def test_stop_escalates_to_sigkill(tmp_path):
    group = ProcessGroup(tmp_path, env={})
    child = group.start("stubborn", [sys.executable, "-c", STUBBORN])
    deadline = time.monotonic() + 10
    while "ready" not in child.log_path.read_text() and time.monotonic() < deadline:
        time.sleep(0.05)
    start = time.monotonic()
    group.stop_all(grace_sec=0.5)
    assert child.returncode == -9
    assert time.monotonic() - start < 5.0
    assert "ready" in child.log_tail()


def test_a_must_run_child_that_exits_cleanly_counts_as_failed(tmp_path):
    group = ProcessGroup(tmp_path, env={})
    done = group.start("done", [sys.executable, "-c", "pass"])
    child = group.start("oneshot", [sys.executable, "-c", "pass"])
    for c in (done, child):
        c.process.wait(timeout=10)
    assert group.failed(must_run=[child]) == [child]
    group.stop_all()

"""Shared test set-up: a DDS domain of this test process's own, and rclpy contexts.

The domain is claimed before any test creates a node, so in-process nodes and the
processes tests start share it, and no other run on the machine hears them. Each of
pytest-xdist's workers claims its own (they run tests side by side: pytest.ini's
``-n 4``), whatever domain it inherits from the process that started it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from choirbot.runner.isolation import claim_domain, isolated_env

if TYPE_CHECKING:
    from rclpy.node import Node

_DOMAIN = claim_domain({})  # a free one, never an inherited ROS_DOMAIN_ID (xdist's controller's)
os.environ.update(isolated_env(_DOMAIN.domain_id))


@pytest.fixture
def context() -> Iterator:
    """A fresh rclpy context, shut down after the test."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


@pytest.fixture
def executor(context) -> Iterator:
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=context)
    try:
        yield ex
    finally:
        ex.shutdown(timeout_sec=0)


def spin_until(executor, predicate: Callable[[], bool], timeout_sec: float, what: str = "condition") -> None:
    """Spin ``executor`` until ``predicate()`` holds; fail the test after ``timeout_sec``."""
    deadline = time.monotonic() + timeout_sec
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_sec:g} s waiting for {what}")
        executor.spin_once(timeout_sec=0.02)


class Spinner:
    """Nodes spinning in an executor on a thread of their own until stopped."""

    def __init__(self, context, nodes: list[Node]) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self.executor.add_node(node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        assert not self._thread.is_alive(), "an executor thread did not stop"
        self.executor.shutdown(timeout_sec=0)


#: The busy loops' niceness: CFS weighs a nice-5 loop at a third of a nice-0 process.
HOG_NICE = 5


@contextmanager
def cpu_hogs() -> Iterator[None]:
    """Busy loops for the block's time, one per core: every core the run does not use,
    and a share of those it does. At nice :data:`HOG_NICE`: beside a run alone a loop
    takes a quarter of a core the run wants, and beside the suite's other workers it
    takes little of theirs (at nice 0 each loop took its fair share from those too,
    for the minute and more the three tests that use them last)."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=lambda: os.nice(HOG_NICE))
            for _ in range(os.cpu_count() or 2)]  # fmt: skip
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


#: Lines of each process log a failing test's report shows.
LOG_TAIL_LINES = 60


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[pytest.TestReport]:
    """A failing test shows the tail of every process log of the runs it started (any
    ``logs/*.log`` under its folders: ``tmp_path``, or a fixture's results folder), so
    that a failure in CI can be diagnosed from CI's output alone."""
    report = yield
    if report.failed:
        folders = {value for value in getattr(item, "funcargs", {}).values() if isinstance(value, Path)}
        for log in sorted({log for folder in folders for log in folder.rglob("logs/*.log")}):
            lines = log.read_text(errors="replace").splitlines()[-LOG_TAIL_LINES:]
            report.sections.append((f"{log} (last {len(lines)} lines)", "\n".join(lines)))
    return report

"""Sweeps for real: a Dask scheduler and workers started with Dask's own commands, a
worker killed mid-sweep, an interrupted sweep resumed, and runs equal to the same runs
alone (``choirbot run``), to the last bit."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
HEXAGON = ROOT / "choirbot_examples" / "scenarios" / "hexagon.yaml"
DASK = Path(sys.executable).parent / "dask"
#: Short runs: the flagship's first 2 s of sim time (a start-up and 200 steps each).
OPTIONS = {"duration": 2}

pytestmark = pytest.mark.slow


def sweep_file(tmp_path: Path, seeds: int, **vary) -> Path:
    path = tmp_path / "seeds.yaml"
    vary = {"initial.perturbation.seed": {"range": [1, seeds + 1]}, **vary}
    path.write_text(yaml.safe_dump({"scenario": str(HEXAGON), "vary": vary, "options": OPTIONS}))
    return path


def sweep(*args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "choirbot.cli", "sweep", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, **popen)  # fmt: skip


def rows_file(out: Path) -> list[dict]:
    path = out / "rows.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def wait_for(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(0.2)


def same_run_alone(tmp_path: Path, seed: int, sweep_run: Path) -> None:
    """``choirbot run`` of the flagship with ``seed``: the same samples as the sweep's run, every digit."""
    out = tmp_path / f"alone-{seed}"
    argv = [sys.executable, "-m", "choirbot.cli", "run", str(HEXAGON), "--seed", str(seed), "--no-plots",
            "--duration", str(OPTIONS["duration"]), "--out", str(out)]  # fmt: skip
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stdout + done.stderr  # 2 s: not converged yet
    assert (out / "trajectories.csv").read_bytes() == (sweep_run / "trajectories.csv").read_bytes()


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """``dask scheduler`` and two ``dask worker`` processes on localhost (TCP), each
    worker in a process group of its own; the scheduler's address and the workers."""
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}  # as a user's shell would have it
    address_file = tmp_path / "scheduler.json"
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("scheduler", "worker-0", "worker-1")}
    scheduler = subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address",
                                  ":0", "--scheduler-file", str(address_file)], env=env, stdout=logs["scheduler"],
                                 stderr=subprocess.STDOUT)  # fmt: skip
    workers = []
    try:
        wait_for(address_file.exists, 60, "the scheduler's address file")
        address = json.loads(address_file.read_text())["address"]
        for i in range(2):
            workers.append(subprocess.Popen([str(DASK), "worker", address, "--nworkers", "1", "--nthreads", "1",
                                             "--host", "127.0.0.1", "--dashboard-address", ":0"], env=env,
                                            stdout=logs[f"worker-{i}"], stderr=subprocess.STDOUT,
                                            start_new_session=True))  # fmt: skip
        yield address, workers
    finally:
        for p in [*workers, scheduler]:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM) if p in workers else p.terminate()
        for p in [*workers, scheduler]:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL) if p in workers else p.kill()
                p.wait()
        for log in logs.values():
            log.close()


def busy_worker(address: str, timeout_s: float = 60.0) -> tuple[int, str, set[int]]:
    """A worker running a run now, from the scheduler's own account: its pid, its
    address, and the runs it holds (within ``timeout_s``: a sweep already over has none)."""
    from dask.distributed import Client

    deadline = time.monotonic() + timeout_s
    with Client(address, timeout=30) as client:
        pids = client.run(os.getpid)  # {worker's address: its pid}
        while time.monotonic() < deadline:
            busy = {w: tasks for w, tasks in client.processing().items() if tasks}
            if busy:
                worker, tasks = next(iter(busy.items()))
                return pids[worker], worker, {int(key.split("-")[2]) for key in tasks}  # choirbot-run-I-...
            time.sleep(0.2)
    raise AssertionError(f"no worker ran a run within {timeout_s:g} s")


def test_a_worker_killed_mid_sweep_loses_no_run_and_runs_equal_runs_alone(tmp_path, dask_cluster):
    address, workers = dask_cluster
    out = tmp_path / "sweep"
    # paced (2 s of wall time a run at least): after two rows the other six keep both
    # workers busy for 6 s or more, however fast the machine (unpaced, they were all done
    # before the scheduler was asked, and the test waited for a busy worker for ever)
    # in groups (two processes of three agents): what a large team's runs are, the same numbers as single's
    proc = sweep(str(sweep_file(tmp_path, 8, options=[{"rtf": 1.0, "groups": 2}])), "--scheduler", address, "--out",
                 str(out))  # fmt: skip
    try:
        wait_for(lambda: len(rows_file(out)) >= 2, 180, "two runs' rows")
        pid, lost, held = busy_worker(address)  # the worker process, under its nanny (the dask worker command)
        victim = next(w for w in workers if pid in worker_pids(w.pid))
        os.killpg(victim.pid, signal.SIGKILL)  # the nanny, the worker and the run's processes
        victim.wait()
        output, _ = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, output
    rows = rows_file(out)
    assert sorted(r["run"] for r in rows) == list(range(8)), output  # every run once: the lost one run again
    # ... by the other worker: of the runs the scheduler said the lost one held, at least one
    # has its row from another (one may have ended between the answer and the kill)
    assert held - {r["run"] for r in rows if r["worker"] == lost}, (held, rows)
    assert {r["outcome"] for r in rows} == {"not converged"} and all(r["failure_reason"] for r in rows)
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["initial.perturbation.seed"] for r in table] == list(range(1, 9))
    assert all(0 < r["sim_time_s"] <= 2.05 and r["min_distance_m"] > 0 for r in table)
    assert "converged: 0 of 8 runs (0 %)" in output
    assert json.loads((Path(table[2]["folder"]) / "metrics.json").read_text())["layout"] == "groups"
    same_run_alone(tmp_path, 3, Path(table[2]["folder"]))  # the single run's, to the bit


def worker_pids(nanny: int) -> set[int]:
    """The nanny and every process under it."""
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(nanny)], capture_output=True, text=True).stdout
    return {nanny, *(int(p) for p in out.split())}


def test_an_interrupted_sweep_resumed_runs_only_what_was_missing(tmp_path):
    """Ctrl-C once the first run's row is in. Each run's team stops for 4 s at t = 1 s
    (``stop_agent``, in ``single``), so the sweep is surely not over by then however
    much the test lags."""
    out = tmp_path / "sweep"
    path = sweep_file(tmp_path, 3, options=[{"stop_agent": 0, "stop_for": 4.0, "at": 1.0}])
    proc = sweep(str(path), "--workers", "1", "--out", str(out), start_new_session=True)
    try:
        wait_for(lambda: len(rows_file(out)) >= 1, 180, "the first run's row")
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C, as a terminal sends it: to the whole group
        output, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 1, output
    first = rows_file(out)
    assert 1 <= len(first) < 3 and "--resume finishes the rest" in output
    # nothing of the interrupted run is left, its team stopped at the Ctrl-C or not (a stop's resumer goes on)
    wait_for(lambda: not subprocess.run(["pgrep", "-f", str(out)], capture_output=True).stdout, 30,
             "the interrupted run's processes to end")  # fmt: skip
    refused = sweep(str(path), "--out", str(out))
    assert refused.wait(60) == 2 and "--resume to finish it" in refused.stdout.read()
    resumed = subprocess.run([sys.executable, "-m", "choirbot.cli", "sweep", str(path), "--workers", "1", "--out",
                              str(out), "--resume"], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert f"{len(first)} of 3 runs were done already" in resumed.stdout
    rows = rows_file(out)
    assert rows[: len(first)] == first  # kept as they were
    assert sorted(r["run"] for r in rows) == [0, 1, 2]  # and each missing run run once
    assert len(pq.read_table(out / "results.parquet")) == 3

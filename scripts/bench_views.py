#!/usr/bin/env python3
"""What watching costs a run: the flagship (``--rtf max``) without a view, with the
Foxglove server and a client subscribed to all of it, and with the pybullet window
(under a virtual X server of this script's own, when Xvfb is installed).

Machines here are shared and noisy, so the configurations take turns, ``--repeats``
times each, in one invocation, and the ratios of their medians to the plain run's are
the comparable numbers. Prints sim and wall time, the real-time factor, the run's CPU
(the runner and every process it started), and the messages the client decoded.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
from contextlib import ExitStack
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the Foxglove client and the Xvfb the tests use

from foxglove_client import FoxgloveClient  # noqa: E402
from xvfb import virtual_display  # noqa: E402

from choirbot.viz.foxglove_server import TOPICS  # noqa: E402

CONFIGS = ("plain", "foxglove", "gui")


def run(config: str, folder: Path, display: str | None) -> dict:
    """One flagship run; its metrics, and (``foxglove``) how many messages a client decoded."""
    argv = [sys.executable, "-u", str(ROOT / "scripts" / "run_formation.py"), "--out", str(folder), "--rtf", "max"]
    env = dict(os.environ)
    if config == "foxglove":
        argv += ["--foxglove", "0"]
    if config == "gui":
        argv.append("--gui")
        env["DISPLAY"] = display
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    received, reader = [0], None
    for line in proc.stdout:
        if found := re.search(r"Foxglove: open ws://localhost:(\d+) ", line):

            def watch(port: int = int(found.group(1))) -> None:
                client = FoxgloveClient(port, TOPICS)
                try:
                    client.wait({TOPICS[0]: sys.maxsize}, timeout=600)  # everything, until the run ends
                except Exception:  # noqa: BLE001 - the run ended: the server closed
                    pass
                received[0] = len(client.received)

            reader = threading.Thread(target=watch, daemon=True)
            reader.start()
        if "running" in line:
            break
    proc.communicate(timeout=600)
    if reader is not None:
        reader.join(60)
    metrics = json.loads((folder / "metrics.json").read_text())
    metrics["client_messages"] = received[0]
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs of each configuration (3)")
    args = parser.parse_args(argv)
    with ExitStack() as stack:
        display = stack.enter_context(virtual_display()) if shutil.which("Xvfb") else None
        configs = [c for c in CONFIGS if c != "gui" or display is not None]
        rows: dict[str, list[dict]] = {c: [] for c in configs}
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        for k in range(args.repeats):
            for config in configs:
                metrics = run(config, tmp / f"{config}-{k}", display)
                rows[config].append(metrics)
                perf = metrics["performance"]
                print(f"{config:9s} run {k}: sim {perf['sim_time_s']:.2f} s in "
                      f"{perf['stepping_wall_time_s']:.2f} s wall (rtf {perf['real_time_factor']:.2f}), "
                      f"CPU {perf['cpu_s']:.1f} s, client decoded {metrics['client_messages']}",
                      flush=True)  # fmt: skip

    def median(config: str, key: str) -> float:
        return float(np.median([m["performance"][key] for m in rows[config]]))

    print(f"\nmedians of {args.repeats} runs each, ratio to plain:")
    print(f"{'config':9s} {'rtf':>6s} {'ratio':>6s} {'wall s':>7s} {'ratio':>6s} {'CPU s':>6s} {'ratio':>6s}")
    for config in configs:
        rtf, wall, cpu = (median(config, k) for k in ("real_time_factor", "stepping_wall_time_s", "cpu_s"))
        print(f"{config:9s} {rtf:6.2f} {rtf / median('plain', 'real_time_factor'):6.2f} "
              f"{wall:7.2f} {wall / median('plain', 'stepping_wall_time_s'):6.2f} "
              f"{cpu:6.1f} {cpu / median('plain', 'cpu_s'):6.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

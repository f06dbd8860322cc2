"""How long the flagship's start-up spends in discovery, over many starts, and how soon
a tool started before a run hears it.

    python3 run.py python scripts/bench_startup.py --starts 20 [--layout per-agent] [--busy 2]
    python3 run.py python scripts/bench_startup.py --starts 8 --observer   # a tool started before each run

Each start is a run of 0.1 s of sim time. Printed per start: ``startup_wall_time_s``
(processes started, their imports, discovery) and ``discovery_wall_time_s`` (from the
last process's nodes to the complete graph, as the runner sees it). A start sees the
complete graph at once when discovery takes less than one announcement period of the
toolbox's Fast DDS profile (0.5 s): none of its announcements was missed.

With ``--observer``, before each run a plain rclpy node (a stand-in for ``ros2 topic
echo`` or a recorder) subscribes to ``/clock`` on the run's domain, started 0.5-3.5 s
(drawn) before the run, once with the toolbox's Fast DDS profile and once without;
printed: the sim time of the first ``/clock`` it heard (each such run is 4 s of sim
time at ``--rtf 1``).
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from choirbot.ros.qos import FASTDDS_PROFILE, PROFILES_VARIABLE
from choirbot.runner import run
from choirbot.runner.isolation import claim_domain
from choirbot.runner.plan import FLAGSHIP

#: One announcement period of the toolbox's profile (choirbot/ros/fastdds.xml).
AT_ONCE_S = 0.5
OBSERVER = """
import sys, time
import rclpy
from rosgraph_msgs.msg import Clock
rclpy.init()
node = rclpy.create_node("observer")
first = []
node.create_subscription(Clock, "/clock", lambda m: first.append(m.clock.sec + m.clock.nanosec * 1e-9), 10)
print("up", flush=True)
while not first:
    rclpy.spin_once(node, timeout_sec=0.05)
print(f"{first[0]:.2f}", flush=True)
"""


def observed_start(folder: Path, profile: bool, ahead_s: float) -> str:
    """The run's domain, a tool on it ``ahead_s`` before the run; what the tool first heard."""
    claim = claim_domain({})  # a free domain, as the runner would take
    env = {k: v for k, v in os.environ.items() if k != PROFILES_VARIABLE}
    env.update(ROS_DOMAIN_ID=str(claim.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    if profile:
        env[PROFILES_VARIABLE] = str(FASTDDS_PROFILE)
    observer = subprocess.Popen([sys.executable, "-c", OBSERVER], env=env, stdout=subprocess.PIPE, text=True)
    try:
        observer.stdout.readline()
        time.sleep(ahead_s)
        saved = os.environ.get("ROS_DOMAIN_ID")
        os.environ["ROS_DOMAIN_ID"] = str(claim.domain_id)
        try:
            run(FLAGSHIP, out=folder, plots=False, duration=4.0, rtf=1.0)
        finally:
            if saved is None:
                os.environ.pop("ROS_DOMAIN_ID")
            else:
                os.environ["ROS_DOMAIN_ID"] = saved
        observer.kill()
        heard = observer.communicate()[0].split()
        return heard[0] if heard else "none"
    finally:
        observer.kill()
        claim.release()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=20)
    parser.add_argument("--layout", default="single")
    parser.add_argument("--busy", type=int, default=0, help="busy loops beside the runs")
    parser.add_argument("--observer", action="store_true", help="a tool started before each run")
    args = parser.parse_args()
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy)]
    folder = Path(tempfile.mkdtemp(prefix="bench-startup-"))
    try:
        if args.observer:
            draws = random.Random(0)
            for k in range(args.starts):
                ahead = draws.uniform(0.5, 3.5)
                heard = {p: observed_start(folder / f"{k}-{p}", p, ahead) for p in (True, False)}
                print(f"start {k}: the tool {ahead:.2f} s ahead heard /clock first at sim t = {heard[True]} s with "
                      f"the toolbox's profile, {heard[False]} s without", flush=True)  # fmt: skip
            return
        startups, discoveries = [], []
        for k in range(args.starts):
            m = run(FLAGSHIP, out=folder / str(k), plots=False, duration=0.1, layout=args.layout).metrics
            startups.append(m["startup_wall_time_s"])
            discoveries.append(m["discovery_wall_time_s"])
            print(f"start {k}: startup {startups[-1]:.3f} s, discovery {discoveries[-1]:.3f} s", flush=True)
        at_once = sum(d < AT_ONCE_S for d in discoveries)
        print(f"{args.layout}, {args.busy} busy loops: startup median {statistics.median(startups):.3f} s "
              f"({min(startups):.3f}-{max(startups):.3f}); discovery median {statistics.median(discoveries):.3f} s "
              f"({min(discoveries):.3f}-{max(discoveries):.3f}); complete graph at once (< {AT_ONCE_S} s) in "
              f"{at_once} of {args.starts}")  # fmt: skip
    finally:
        for b in busy:
            b.kill()


if __name__ == "__main__":
    main()

"""Delivery on a loaded machine: the toolbox's Fast DDS profile is the one loaded, more
than 32 processes on one machine all find each other, and a process going down waits
for its subscribers' acknowledgements."""

import os
import select
import subprocess
import sys
import textwrap
import time

import pytest
import rclpy
from std_msgs.msg import String

from choirbot.ros.qos import FASTDDS_PROFILE, PROFILES_VARIABLE
from choirbot.ros.spin import deliver_published

#: A toolbox process: prints the profile it gave Fast DDS, after a writer exists.
WRITER = (
    "import os, rclpy; from std_msgs.msg import String; from choirbot.ros.spin import init_with_stop_signals; "
    "init_with_stop_signals(); rclpy.create_node('writer').create_publisher(String, 'x', 10); "
    f"print(os.environ['{PROFILES_VARIABLE}'])"
)
READER = (
    "import rclpy; from std_msgs.msg import String; rclpy.init(); n = rclpy.create_node('reader'); "
    "n.create_subscription(String, '/delivery_test', lambda m: None, 10); rclpy.spin(n)"
)


def start_writer(profile: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != PROFILES_VARIABLE}
    if profile is not None:
        env[PROFILES_VARIABLE] = profile
    return subprocess.run([sys.executable, "-c", WRITER], env=env, capture_output=True, text=True, timeout=60)


def test_fast_dds_loads_the_toolbox_profile_unless_the_user_names_one(tmp_path):
    ours = start_writer(None)
    assert ours.returncode == 0, ours.stderr
    assert ours.stdout.splitlines()[-1] == str(FASTDDS_PROFILE)
    assert "XMLPARSER" not in ours.stdout + ours.stderr  # Fast DDS logs it when a profile does not parse
    broken = tmp_path / "broken.xml"
    broken.write_text(FASTDDS_PROFILE.read_text().replace("</dds>", ""))
    theirs = start_writer(str(broken))
    assert theirs.stdout.splitlines()[-1] == str(broken)
    assert "XMLPARSER" in theirs.stdout + theirs.stderr


#: A toolbox process among ``n``: says when its participant is up and, told that every
#: one is, prints how many of their nodes it found (all, or at its deadline) and which it
#: did not, then stays on the graph (for the others still looking) until told to go.
PROBE = textwrap.dedent("""
    import sys, time, rclpy
    from choirbot.ros.spin import init_with_stop_signals

    init_with_stop_signals()
    n = int(sys.argv[1])  # a node with no endpoints of its own but one: discovery is what is tested
    node = rclpy.create_node(f"probe_{sys.argv[2]}", start_parameter_services=False, enable_rosout=False)
    print("up", flush=True)
    sys.stdin.readline()  # every probe is up
    found, end = set(), time.monotonic() + 90
    while len(found) < n and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.2)
        found = {name for name in node.get_node_names() if name.startswith("probe_")}
    # how many, who is missing (after "found": Fast DDS logs to the same stdout)
    print("found", len(found), *sorted(set(f"probe_{k}" for k in range(n)) - found), flush=True)
    sys.stdin.read()
""")


#: Probes started at once.
BATCH = 6
#: Wall seconds the probes have to start and report, their own 90 s deadline included.
PROBES_DEADLINE_SEC = 300.0


def read_until(proc: subprocess.Popen, word: str, deadline: float, logged: list[str]) -> str:
    """The first line of ``proc``'s that starts with ``word``; what came before, kept in ``logged``."""
    while True:
        ready, _, _ = select.select([proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
        assert ready, f"no {word!r} within {PROBES_DEADLINE_SEC:g} s; logged: {logged}"
        line = proc.stdout.readline()
        assert line, f"ended without {word!r}; logged: {logged}"
        if line.startswith(word):
            return line
        logged.append(line.strip())


@pytest.mark.slow
def test_more_than_32_processes_on_one_machine_all_find_each_other():
    """Discovery on localhost reaches participant ids 0-31 alone unless the profile
    widens it (choirbot/ros/fastdds.xml): of 36 processes, at least four have ids of 32
    or more, which would never have found each other.

    The probes start :data:`BATCH` at a time, each batch once the one before has its
    participants: Fast DDS 2.14 gives a process 2 s to open a shared-memory port that
    others are opening too, then breaks the port's lock (eProsima/Fast-DDS#6117), and 36
    participants made at once on a busy machine were seen to lose one (its log: a
    shared-memory port it failed to open)."""
    n = 36
    deadline = time.monotonic() + PROBES_DEADLINE_SEC
    probes: list[subprocess.Popen] = []
    logged: list[str] = []
    try:
        for first in range(0, n, BATCH):
            batch = [subprocess.Popen([sys.executable, "-c", PROBE, str(n), str(k)], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, text=True)
                     for k in range(first, min(first + BATCH, n))]  # fmt: skip
            probes += batch
            for p in batch:
                read_until(p, "up", deadline, logged)
        for p in probes:
            p.stdin.write("look\n")
            p.stdin.flush()
        found, missing = [], {}
        for k, p in enumerate(probes):
            _, count, *unheard = read_until(p, "found ", deadline, logged).split()
            found.append(int(count))
            missing.update({f"probe_{k}": unheard} if unheard else {})
    finally:
        for p in probes:
            try:
                p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.communicate()
    assert found == [n] * n, f"who did not find whom: {missing}; logged: {logged}"


def test_deliver_published_waits_for_a_live_reader_and_names_the_topic_of_a_dead_one(context):
    node = rclpy.create_node("delivery_writer", context=context, start_parameter_services=False)
    publisher = node.create_publisher(String, "/delivery_test", 10)
    reader = subprocess.Popen([sys.executable, "-c", READER])
    try:
        deadline = time.monotonic() + 30
        while publisher.get_subscription_count() < 1:
            if time.monotonic() > deadline:
                pytest.fail("the reader process never matched")
            time.sleep(0.05)
        for k in range(5):
            publisher.publish(String(data=str(k)))
        assert deliver_published([node], 10.0) == []
        reader.kill()
        reader.wait()
        publisher.publish(String(data="to nobody alive"))  # the dead reader stays matched until its lease ends
        started = time.monotonic()
        assert deliver_published([node], 0.5) == ["/delivery_test"]
        assert time.monotonic() - started >= 0.5  # it waited its time before naming the topic
    finally:
        reader.kill()
        reader.wait()
        node.destroy_node()

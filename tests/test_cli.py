"""The ros2cli-style ``choirbot`` command, as separate processes against a live run."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import cpu_hogs
from geometry_msgs.msg import Twist

from choirbot.core.naming import agent_namespace
from choirbot.ros.introspection import IntrospectionError, bandwidth_stats, message_class, message_to_data, rate_stats
from choirbot.runner import run
from choirbot.runner.isolation import CLI_VARIABLE
from choirbot.runner.plan import FLAGSHIP

ROOT = Path(__file__).resolve().parents[1]


def test_rate_and_bandwidth_statistics():
    s = rate_stats([0.0, 0.02, 0.04, 0.07])
    assert s["rate"] == pytest.approx(3 / 0.07)
    assert (s["min"], s["max"], s["window"]) == (pytest.approx(0.02), pytest.approx(0.03), 3)
    b = bandwidth_stats([0.0, 1.0, 2.0], [100, 100, 300])
    assert b["bytes_per_sec"] == pytest.approx(200.0)
    with pytest.raises(IntrospectionError):
        rate_stats([1.0])


def test_types_by_name_and_messages_as_data():
    assert message_class("geometry_msgs/msg/Twist") is Twist
    assert message_class("geometry_msgs/Twist") is Twist
    with pytest.raises(IntrospectionError, match="unknown message type 'nope_msgs/msg/X'"):
        message_class("nope_msgs/msg/X")
    msg = Twist()
    msg.linear.x = 0.5
    assert message_to_data(msg)["linear"] == {"x": 0.5, "y": 0.0, "z": 0.0}


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """A flagship run kept going (tolerance it cannot reach), paced to the wall clock
    (``--rtf 0.5``: half the CPU of real time), while the CLI looks at it.

    It runs while other tests start runs of their own, so it claims a DDS domain of its
    own (no ROS_DOMAIN_ID given); the CLI joins it with ``--run``.
    """
    out = tmp_path_factory.mktemp("cli") / "run"
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    proc = subprocess.Popen(
        [sys.executable, "-u", str(ROOT / "scripts" / "run_formation.py"), "--out", str(out),
         "--tol", "1e-6", "--duration", "300", "--rtf", "0.5", "--no-plots"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
    )  # fmt: skip
    for line in proc.stdout:
        if "running" in line:
            break
    assert proc.poll() is None, "the run ended early"
    yield out
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)  # it writes its results first


def cli(run: Path, *args: str, spin_time: float = 1.0, timeout: float = 60) -> str:
    argv = [sys.executable, "-m", "choirbot.cli", "--run", str(run), "--spin-time", str(spin_time), *args]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stderr
    return result.stdout


@pytest.mark.slow
def test_topic_list_shows_every_agent_topic_with_its_type(live_run):
    listed = set(cli(live_run, "topic", "list", "-t", spin_time=4.0).splitlines())  # a late joiner: 0-3 s
    for i in range(6):
        assert f"/{agent_namespace(i)}/odom [nav_msgs/msg/Odometry]" in listed
        assert f"/{agent_namespace(i)}/cmd_vel [geometry_msgs/msg/Twist]" in listed
        assert f"/{agent_namespace(i)}/velocity [choirbot_interfaces/msg/SignedVector3]" in listed
        assert f"/{agent_namespace(i)}/communicator [choirbot_interfaces/msg/NeighborData]" in listed
    assert "/clock [rosgraph_msgs/msg/Clock]" in listed
    nodes = cli(live_run, "node", "list", spin_time=4.0).splitlines()
    assert {"/simulator", "/agent_3/guidance", "/agent_3/controller", "/run_monitor"} <= set(nodes)


@pytest.mark.slow
def test_the_default_discovery_shows_the_whole_graph_every_time(live_run):
    """A graph of many endpoints arrives over seconds: each call waits until it stops
    changing, so three calls in a row each show all of it, with every endpoint's node."""
    for _ in range(3):
        listed = set(cli(live_run, "topic", "list").splitlines())
        assert {"/team/state", "/team/markers", "/team/metric", "/team/run_end"} <= listed, listed
        assert {f"/{agent_namespace(i)}/{name}" for i in range(6) for name in ("odom", "cmd_vel", "velocity")} <= listed
    info = cli(live_run, "topic", "info", "/agent_0/cmd_vel", "-v")
    assert "_NODE_NAME_UNKNOWN_" not in info and "Node name: controller" in info, info


@pytest.mark.slow
def test_topic_echo_once_prints_one_message(live_run):
    out = cli(live_run, "topic", "echo", "/agent_2/odom", "--once")
    assert out.count("---") == 1
    assert "frame_id: odom" in out and "child_frame_id: base_footprint" in out


@pytest.mark.slow
def test_topic_info_counts_endpoints(live_run):
    out = cli(live_run, "topic", "info", "/agent_1/cmd_vel", "-v", spin_time=4.0)  # both ends discovered
    assert "Type: geometry_msgs/msg/Twist" in out
    assert "Publisher count: 1" in out and "Subscription count: 1" in out
    assert "Node name: controller" in out and "Node name: simulator" in out


@pytest.mark.slow
def test_topic_hz_reports_the_odom_rate(live_run):
    out = cli(live_run, "topic", "hz", "/agent_0/odom", "--use-sim-time", "--max-reports", "3")
    rates = [float(r) for r in re.findall(r"average rate: ([0-9.]+)", out)]
    assert len(rates) == 3
    assert rates[-1] == pytest.approx(100.0, rel=0.10)  # lockstep: every step of the 100 Hz clock, in sim time


@pytest.mark.slow
def test_topic_bw_reports_bytes(live_run):
    out = cli(live_run, "topic", "bw", "/agent_0/cmd_vel", "--max-reports", "1")
    assert re.search(r"[0-9.]+ KB/s from \d+ messages", out), out
    assert "Message size mean: 52.00 B" in out  # a CDR-serialised Twist


@pytest.mark.slow
def test_param_list_and_get_reach_the_running_nodes(live_run):
    """The toolbox's nodes answer ``ros2 param`` (here ``choirbot param``, the same
    services): every declared parameter is listed, and values read back as run."""
    names = cli(live_run, "param", "list", "/agent_0/guidance").split()
    assert {"agent_id", "gain", "in_neigh", "lockstep", "update_frequency", "use_sim_time"} <= set(names)
    assert names == sorted(names)
    assert cli(live_run, "param", "get", "/agent_0/guidance", "agent_id") == "Integer value is: 0\n"
    assert cli(live_run, "param", "get", "/agent_3/guidance", "in_neigh") == "Integer values are: [0, 2, 4]\n"
    assert cli(live_run, "param", "get", "/agent_1/controller", "max_linear_speed") == "Double value is: 0.22\n"
    assert cli(live_run, "param", "get", "/simulator", "robot") == "String value is: turtlebot3_burger\n"
    result = subprocess.run(
        [sys.executable, "-m", "choirbot.cli", "--run", str(live_run), "param", "list", "/agent_9/guidance"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 1 and "node /agent_9/guidance has no parameter services" in result.stderr


@pytest.mark.slow
def test_sigterm_stops_a_topic_tool_as_ctrl_c_does():
    proc = subprocess.Popen([sys.executable, "-m", "choirbot.cli", "topic", "hz", "/nobody/publishes"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    time.sleep(3.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "Traceback" not in err, err


def test_unknown_run_folder_is_a_clear_error(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "choirbot.cli", "--run", str(tmp_path), "topic", "list"], capture_output=True, text=True
    )
    assert result.returncode == 1
    assert f"{tmp_path}/ros_env.json not found" in result.stderr


@pytest.mark.slow
def test_recorded_flagship_beside_cpu_hogs_reads_back_with_another_reader_and_nothing_is_lost(tmp_path):
    """On a loaded machine the recorder falls behind and its shared-memory queue
    overflows: the run's publishers must repair that, and deliver before they exit."""
    from collections import Counter

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out, bag = tmp_path / "run", tmp_path / "flagship.mcap"
    with cpu_hogs():  # half the flagship's run: the recorder falls behind from its first seconds
        result = run(FLAGSHIP, out=out, record=bag, plots=False, duration=6.0)
    assert result.complete, result.end_reason
    counts: Counter = Counter()
    frames, clock = set(), []
    with open(bag, "rb") as f:  # decodes every message with the bag's own schemas
        for _, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic.endswith("/odom"):
                frames.add((msg.header.frame_id, msg.child_frame_id))
            if channel.topic == "/clock":
                clock.append(msg.clock.sec + msg.clock.nanosec * 1e-9)
    assert frames == {("odom", "base_footprint")}
    recording = result.metrics["recording"]
    # /clock; odom, cmd_vel, velocity, communicator per agent; the team's markers and metric
    assert len(recording["topics"]) == 1 + 6 * 4 + 2
    for topic, numbers in recording["topics"].items():
        assert numbers["published"] > 0, topic
        assert counts[topic] == numbers["published"], (topic, counts[topic], numbers)
    assert recording["lost"] == 0
    info = cli_offline("bag", "info", str(bag))
    assert "Topic: /agent_0/odom | Type: nav_msgs/msg/Odometry | Count: " in info
    duration = float(re.search(r"Duration: +([0-9.]+)s", info).group(1))  # logged in sim time, as the run ran
    # (the simulator steps on until the runner's pause reaches it: on a loaded machine, seconds more)
    assert result.metrics["sim_time_s"] <= duration and abs(duration - (max(clock) - min(clock))) < 0.1, duration
    plots = cli_offline("plot", str(bag), "--scenario", str(out / "scenario.yaml"), "--out", str(tmp_path / "plots"))
    assert len(plots.split()) == 6  # five PNGs and the video
    assert (tmp_path / "plots" / "trajectories.png").read_bytes()[:4] == b"\x89PNG"


#: A bound against a hang, not a speed: the bag's plots take 2.4 CPU s (15.6 s of wall
#: time beside 12 busy loops), and at the suite's busiest moment they took over 60 s.
OFFLINE_TIMEOUT_S = 300


def cli_offline(*args: str) -> str:
    result = subprocess.run([sys.executable, "-m", "choirbot.cli", *args], capture_output=True, text=True,
                            timeout=OFFLINE_TIMEOUT_S)  # fmt: skip
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_help_and_unknown_commands_say_what_there_is():
    run_help = subprocess.run([sys.executable, "-m", "choirbot.cli", "run", "--help"], capture_output=True, text=True)
    assert run_help.returncode == 0 and run_help.stdout.startswith("usage: choirbot run [-h]"), run_help.stderr
    assert "--kill-agent ID" in run_help.stdout
    unknown = subprocess.run([sys.executable, "run.py", "frobnicate"], capture_output=True, text=True, cwd=ROOT)
    assert unknown.returncode == 2  # the choirbot command's verbs, in the user's terms
    assert unknown.stderr.startswith("usage: python3 run.py [-h] [--run RUN]"), unknown.stderr
    assert "invalid choice: 'frobnicate' (choose from 'run', 'sweep', 'topic'," in unknown.stderr, unknown.stderr
    helped = subprocess.run([sys.executable, "run.py", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert helped.returncode == 0 and "python3 run.py formation [options]" in helped.stdout, helped.stderr
    assert "{run,sweep,topic,plot,bag,view,node,param}" in helped.stdout, helped.stdout


def test_run_py_and_the_runner_name_the_command_line_alike():
    run_py = (ROOT / "run.py").read_text()
    assert f'CLI_VARIABLE = "{CLI_VARIABLE}"' in run_py  # run.py runs before the project is installed


@pytest.mark.slow
def test_the_hint_a_run_prints_works_as_printed_in_the_readme_s_shell(tmp_path):
    """The README's shell: the clone's folder, plain python3, no environment activated."""
    venv_bin = str(Path(sys.executable).parent)
    path = os.pathsep.join(d for d in os.environ["PATH"].split(os.pathsep) if d != venv_bin)
    unset = ("ROS_DOMAIN_ID", "VIRTUAL_ENV", CLI_VARIABLE)
    env = {**{k: v for k, v in os.environ.items() if k not in unset}, "PATH": path}
    python3 = shutil.which("python3", path=path) or sys.executable
    out = tmp_path / "run"
    proc = subprocess.Popen([python3, "run.py", "formation", "--out", str(out), "--tol", "1e-6", "--duration", "300",
                             "--rtf", "1", "--no-plots"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)  # fmt: skip
    try:
        hint = None
        for line in proc.stdout:
            if "look inside with: " in line:
                hint = line.split("look inside with: ")[1].strip()
            if "running" in line:
                break
        assert hint == f"python3 run.py --run {out} topic list", hint
        listed = subprocess.run(hint, shell=True, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
        assert listed.returncode == 0 and "/agent_0/odom" in listed.stdout.split(), listed.stdout + listed.stderr
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=120)

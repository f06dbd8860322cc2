"""The simulator as Crazyswarm2's server: a client written for real Crazyflies (plain
rclpy, Crazyswarm2's types and names) takes one off, moves it, lands the team, and
watches it on /cf0/pose and /tf, over real DDS."""

from __future__ import annotations

from pathlib import Path

import pytest
from builtin_interfaces.msg import Duration
from choirbot_interfaces.msg import SignedFullState
from conftest import spin_until
from crazyflie_interfaces.msg import FullState, Hover
from crazyflie_interfaces.srv import GoTo, Land, Takeoff
from geometry_msgs.msg import Point, PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from tf2_msgs.msg import TFMessage

from choirbot.core.quadrotor import CRAZYFLIE
from choirbot.ros.qos import TEAM_QOS
from sim_bridge.simulator import Simulator

REST_Z = CRAZYFLIE.height / 2  # a landed flyer's centre


def crazyswarm_server(context, executor, **extra):
    """Two Crazyflies on the floor, waiting for a takeoff call, free-running at 4 times
    real time; and a client node."""
    params = {"robot": "crazyflie", "mode": "rigid", "physics_rate_hz": 240.0, "clock_rate_hz": 40.0,
              "odom_rate_hz": 20.0, "real_time_factor": 4.0, "spawn_namespaces": ["cf0", "cf1"],
              "spawn_poses": [0.0, 0.0, 0.0, 1.0, 0.0, 0.0], **extra}  # fmt: skip
    sim = Simulator(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    client = Node("crazyswarm_client", context=context)
    for node in (sim, client):
        executor.add_node(node)
    yield sim, client
    for node in (sim, client):
        node.destroy_node()


@pytest.fixture
def server(context, executor):
    yield from crazyswarm_server(context, executor)


@pytest.fixture
def real_server(context, executor):
    """As real Crazyflies: no landing of their own when setpoints stop (a rehearsal's)."""
    yield from crazyswarm_server(context, executor, cmd_vel_timeout_sec=0.0)


def call(executor, node: Node, srv_type, name: str, request) -> None:
    client = node.create_client(srv_type, name)
    spin_until(executor, client.service_is_ready, 10.0, f"service {name}")
    future = client.call_async(request)
    spin_until(executor, future.done, 10.0, f"answer from {name}")


def test_a_crazyswarm2_client_takes_off_moves_and_lands_a_crazyflie(server, executor):
    sim, client = server
    poses: dict[str, PoseStamped] = {}
    frames: set[tuple[str, str]] = set()
    for name in ("cf0", "cf1"):
        client.create_subscription(PoseStamped, f"/{name}/pose", lambda msg, name=name: poses.update({name: msg}), 10)
    client.create_subscription(TFMessage, "/tf", lambda msg: frames.update(
        (t.header.frame_id, t.child_frame_id) for t in msg.transforms), 10)  # fmt: skip

    def z(name: str) -> float:
        return poses[name].pose.position.z if name in poses else -1.0

    spin_until(executor, lambda: len(poses) == 2, 10.0, "both poses")
    assert poses["cf0"].header.frame_id == "world" and z("cf0") == pytest.approx(REST_Z, abs=1e-3)

    call(executor, client, Takeoff, "/cf0/takeoff", Takeoff.Request(height=0.5, duration=Duration(sec=2)))
    spin_until(executor, lambda: sim.world.phase("cf0") == "flying", 20.0, "cf0 to be flying")
    (_, _), (took_off, _), (flying, _) = sim.world.phases("cf0")
    assert 1.7 < flying - took_off < 2.2  # the duration asked
    spin_until(executor, lambda: abs(z("cf0") - 0.5) < 0.02, 5.0, "cf0's pose at 0.5 m")
    assert z("cf1") == pytest.approx(REST_Z, abs=1e-3)  # only cf0 was asked

    call(executor, client, GoTo, "/cf0/go_to", GoTo.Request(goal=Point(x=0.5, y=0.0, z=0.8), duration=Duration(sec=1)))
    spin_until(executor, lambda: abs(poses["cf0"].pose.position.x - 0.5) < 0.01 and abs(z("cf0") - 0.8) < 0.01, 20.0,
               "cf0 at (0.5, 0, 0.8)")  # fmt: skip
    assert ("world", "cf0") in frames and ("world", "cf1") in frames

    # nonsense and other groups move nobody
    call(executor, client, Takeoff, "/all/takeoff", Takeoff.Request(height=-1.0))
    call(executor, client, Land, "/all/land", Land.Request(group_mask=2))
    call(executor, client, GoTo, "/cf0/go_to", GoTo.Request(goal=Point(z=-0.79), relative=True))  # 1 cm up: too low
    assert sim.world.command("cf0") == (0.0,) * 9 and sim.world.state("cf0").z == pytest.approx(0.8, abs=0.01)
    assert [p for _, p in sim.world.phases("cf1")] == ["landed"] and sim.world.phase("cf0") == "flying"

    call(executor, client, Land, "/all/land", Land.Request(height=0.0, duration=Duration(sec=2)))
    spin_until(executor, lambda: sim.world.phase("cf0") == "landed", 20.0, "cf0 to land")
    spin_until(executor, lambda: z("cf0") == pytest.approx(REST_Z, abs=2e-3), 5.0, "cf0's pose on the floor")
    assert [p for _, p in sim.world.phases("cf0")] == ["landed", "taking off", "flying", "landing", "landed"]
    assert poses["cf0"].pose.position.x == pytest.approx(0.5, abs=0.02)  # down where it was


def test_full_state_setpoints_fly_a_crazyflie_the_client_took_off(server, executor):
    """A setpoint on /cf1/cmd_full_state, as a Crazyswarm2 client streams them: the flyer
    follows it once flying; when the setpoints stop, the simulator lands it. Hover
    setpoints on /cf0/cmd_hover fly cf0 at their speed and height."""
    sim, client = server
    call(executor, client, Takeoff, "/all/takeoff", Takeoff.Request(height=0.4))
    spin_until(executor, lambda: sim.world.phase("cf1") == "flying", 20.0, "the team to be flying")
    setpoint = FullState()
    setpoint.pose.position.x, setpoint.pose.position.y, setpoint.pose.position.z = 1.0, 0.5, 0.6
    publisher = client.create_publisher(FullState, "/cf1/cmd_full_state", 10)
    timer = client.create_timer(0.02, lambda: publisher.publish(setpoint))
    spin_until(executor, lambda: sim.world.command("cf1")[:3] == (1.0, 0.5, 0.6), 10.0, "the setpoint to arrive")
    spin_until(executor, lambda: abs(sim.world.state("cf1").y - 0.5) < 0.01, 20.0, "cf1 at the setpoint")
    client.destroy_timer(timer)
    hover = client.create_publisher(Hover, "/cf0/cmd_hover", 10)  # a teleoperator's: 0.2 m/s ahead, at 0.7 m
    timer = client.create_timer(0.02, lambda: hover.publish(Hover(vx=0.2, z_distance=0.7)))
    spin_until(executor, lambda: sim.world.phase("cf1") == "landed", 20.0, "cf1 landed by the watchdog")
    spin_until(executor, lambda: abs(sim.world.state("cf0").z - 0.7) < 0.01, 20.0, "cf0 at 0.7 m")
    assert sim.world.state("cf0").v == pytest.approx(0.2, abs=0.02)  # flying ahead at the hover's speed


def test_a_flyers_watchdog_lands_it_through_crazyswarm2s_services_and_then_passes_nothing_on(
    real_server, executor, context, capfd
):
    """The watchdog between an agent and its Crazyflie, remapped to the flyer's names as
    the runner remaps it: setpoints pass while they come; once they stop it lands the
    flyer (notify_setpoints_stop, land), and a setpoint after that is not passed on."""
    from choirbot.core.scenario import load_scenario
    from choirbot.runner.laws import resolve_law
    from choirbot.runner.parameters import remappings
    from choirbot.safety import FlyerWatchdog

    sim, client = real_server
    scenario = load_scenario(Path(__file__).resolve().parents[1] / "choirbot_examples/scenarios/octahedron.yaml")
    scenario.watchdog_s = 0.25
    rules = [arg for rule in remappings(scenario, resolve_law(scenario), 0)["watchdog"] for arg in ("-r", rule)]
    watchdog = FlyerWatchdog(context=context, namespace="agent_0", cli_args=["--ros-args", *rules],
                             parameter_overrides=[Parameter("robot", value="crazyflie")])  # fmt: skip
    assert "cmd_full_state_agent -> cmd_full_state, land after " in capfd.readouterr().err  # what it does, said
    executor.add_node(watchdog)
    call(executor, client, Takeoff, "/cf0/takeoff", Takeoff.Request(height=0.5))
    spin_until(executor, lambda: sim.world.phase("cf0") == "flying", 20.0, "cf0 to be flying")
    setpoint = SignedFullState()  # as the agent's controller sends it (unsigned: no team key here)
    setpoint.pose.position.x, setpoint.pose.position.z = 0.3, 0.5
    agent = client.create_publisher(SignedFullState, "/agent_0/cmd_full_state_agent", TEAM_QOS)
    timer = client.create_timer(0.02, lambda: agent.publish(setpoint))
    spin_until(executor, lambda: abs(sim.world.state("cf0").x - 0.3) < 0.01, 20.0, "cf0 at the agent's setpoint")
    client.destroy_timer(timer)  # the agent dies
    spin_until(executor, lambda: sim.world.phase("cf0") == "landed", 20.0, "cf0 landed by its watchdog")
    phases = [p for _, p in sim.world.phases("cf0")]
    assert phases[-2:] == ["landing", "landed"] and watchdog.counts["stops"] == 1, watchdog.counts
    spin_until(executor, lambda: agent.publish(setpoint) or watchdog.counts["after_landing"] > 0, 10.0,
               "a setpoint after the landing")  # fmt: skip
    assert [p for _, p in sim.world.phases("cf0")] == phases  # it stays down
    watchdog.destroy_node()

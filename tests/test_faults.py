"""Poisoned input against a live system: two agents and the simulator in one process.

Each agent's guidance and controller spin in an executor of their own (a thread), as
they would in their own processes; a rogue node floods every topic with NaN and
malformed messages, a volley each sim step. Everything it sends must be dropped and counted, and the two
robots must still reach their desired distance: in lockstep (as every orchestrated run)
at 6 s of sim time exactly, whatever the load; on timers (as on real robots, where a
starved agent may hold for a round) within a generous bound of wall time.
"""

import math
from collections.abc import Iterator

import numpy as np
import pytest
from choirbot_interfaces.msg import NeighborData, SignedVector3
from choirbot_interfaces.srv import SpawnRobot
from conftest import Spinner, spin_until
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Empty

from choirbot.communicator import NEIGHBOR_WIRE, QOS
from choirbot.core.naming import agent_namespace
from choirbot.ros.qos import TEAM_QOS
from choirbot.runner.parameters import EXCHANGE_TIMEOUT_SEC
from choirbot_examples.formationcontrol import make_controller, make_guidance
from sim_bridge.simulator import CLOCK_QOS, Simulator

DISTANCE = 1.0
#: On timers the nodes must keep up with a free-running clock, flood included: a rate a
#: real TurtleBot3 stack uses, which a slow machine sustains too.
TIMER_RATE_HZ = 10.0


def agent_nodes(context, i: int, lockstep: bool) -> list[Node]:
    common = [
        Parameter("use_sim_time", value=not lockstep),
        Parameter("agent_id", value=i),
        Parameter("lockstep", value=lockstep),
    ]
    guidance = make_guidance(
        namespace=agent_namespace(i),
        context=context,
        parameter_overrides=[
            *common,
            Parameter("N", value=2),
            Parameter("in_neigh", value=[1 - i]),
            Parameter("out_neigh", value=[1 - i]),
            Parameter("weights", value=[0.0, DISTANCE] if i == 0 else [DISTANCE, 0.0]),
            Parameter("gain", value=1.0),
            *([Parameter("exchange_timeout_sec", value=EXCHANGE_TIMEOUT_SEC)] if lockstep else []),
            *([] if lockstep else [Parameter("update_frequency", value=TIMER_RATE_HZ)]),
        ],
    )
    return [guidance, make_controller(namespace=agent_namespace(i), context=context, parameter_overrides=common)]


@pytest.fixture(params=["lockstep", "timers"])
def system(request, context, executor) -> Iterator:
    lockstep = request.param == "lockstep"
    sim = Simulator(
        context=context,
        parameter_overrides=[
            Parameter("paused", value=True),
            Parameter("lockstep", value=lockstep),
            Parameter("real_time_factor", value=0.0 if lockstep else 1.0),
            *([Parameter("pause_at_sec", value=6.0)] if lockstep else []),  # judged at that step
            *[Parameter(rate, value=TIMER_RATE_HZ) for rate in ("clock_rate_hz", "odom_rate_hz") if not lockstep],
        ],
    )
    client = Node("test_client", context=context)
    executor.add_node(client)
    sim_spinner = Spinner(context, [sim])
    spawn = client.create_client(SpawnRobot, "/spawn_robot")
    spin_until(executor, spawn.service_is_ready, 10.0, "/spawn_robot")
    for i, (x, yaw) in enumerate([(0.0, 0.0), (1.6, math.pi)]):  # facing each other, 1.6 m apart
        future = spawn.call_async(SpawnRobot.Request(robot_namespace=agent_namespace(i), x=x, y=0.0, yaw=yaw))
        spin_until(executor, future.done, 10.0, "spawn")
        assert future.result().success
    agents = [agent_nodes(context, i, lockstep) for i in (0, 1)]
    spinners = [Spinner(context, nodes) for nodes in agents]
    yield sim, agents, client
    for s in [*spinners, sim_spinner]:
        s.stop()
    for node in [sim, client, *agents[0], *agents[1]]:
        node.destroy_node()


@pytest.mark.slow
def test_poisoned_messages_are_dropped_and_robots_reach_their_distance(system, executor):
    sim, agents, client = system
    (guidance0, controller0), (guidance1, _) = agents
    nan = float("nan")
    bad_odom = Odometry()
    bad_odom.pose.pose.position.x = nan
    bad_cmd = Twist()
    bad_cmd.linear.x = nan
    floods = [
        (client.create_publisher(Odometry, "/agent_0/odom", 10), bad_odom),
        (client.create_publisher(SignedVector3, "/agent_0/velocity", TEAM_QOS), SignedVector3(x=nan, y=0.0, z=0.0)),
        (client.create_publisher(Twist, "/agent_1/cmd_vel", TEAM_QOS), bad_cmd),
        (client.create_publisher(NeighborData, NEIGHBOR_WIRE.topic(0), QOS),
         NeighborData(sender=0, round=10**9, payload=[nan, 0.0, 0.0])),
        (client.create_publisher(NeighborData, NEIGHBOR_WIRE.topic(0), QOS),
         NeighborData(sender=1, round=10**9, payload=[0.0, 0.0, 0.0])),  # impostor
        (client.create_publisher(NeighborData, NEIGHBOR_WIRE.topic(1), QOS),
         NeighborData(sender=1, round=10**9, payload=[1.0, 2.0])),  # wrong size
        (client.create_publisher(NeighborData, NEIGHBOR_WIRE.topic(1), QOS),
         NeighborData(sender=1, round=10**9, payload=[5.0, 5.0, 0.0])),  # from the far future
    ]  # fmt: skip
    spin_until(executor, lambda: all(pub.get_subscription_count() for pub, _ in floods), 10.0, "rogue publishers")
    # one volley per sim step: as much junk per step on a slow machine as on a fast one
    client.create_subscription(Clock, "/clock", lambda _: [pub.publish(msg) for pub, msg in floods], CLOCK_QOS)

    unpause = client.create_client(Empty, "/unpause_physics")
    spin_until(executor, unpause.service_is_ready, 10.0, "/unpause_physics")
    spin_until(executor, unpause.call_async(Empty.Request()).done, 10.0, "unpause")

    def distance() -> float:
        a, b = sim.world.state("agent_0"), sim.world.state("agent_1")
        return math.hypot(a.x - b.x, a.y - b.y)

    if sim.lockstep:
        spin_until(executor, lambda: sim.paused and sim.sim_time_ns >= 6e9, 120.0, "the pause at 6 s of sim time")
        assert distance() == pytest.approx(DISTANCE, abs=0.03)
        assert not guidance0.holding and not guidance1.holding, "a healthy neighbour looks absent"
    else:  # wall-time exchange timeouts beside a free-running clock: how soon depends on the load
        spin_until(executor, lambda: abs(distance() - DISTANCE) < 0.03, 120.0, "the robots at their distance")
    assert guidance0.rejected_poses > 0
    assert controller0.rejected_velocities > 0
    assert sim.rejected_commands > 0
    assert guidance1.communicator.rejected > 0  # NaN payload and impostor on agent 0's topic
    assert guidance0.communicator.rejected > 0  # wrong size and far-future round on agent 1's topic
    assert np.all(np.isfinite(guidance0.current_pose.position))

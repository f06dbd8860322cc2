"""Neighbour exchange among real nodes over DDS (one process, one thread per agent)."""

import threading
import time

import numpy as np
import pytest
from choirbot_interfaces.msg import NeighborData
from conftest import spin_until
from rclpy.duration import Duration
from rclpy.node import Node

from choirbot.communicator import NEIGHBOR_WIRE, QOS, Communicator
from choirbot.core.naming import agent_namespace

# A triangle: every agent hears the two others.
NEIGHBORS = {0: [1, 2], 1: [0, 2], 2: [0, 1]}


@pytest.fixture
def agents(context, executor):
    """Three agents' owner nodes and communicators, connected to one another."""
    owners = [Node("owner", namespace=agent_namespace(i), context=context) for i in NEIGHBORS]
    # a generous bound: rounds that must complete do, however loaded the machine (tests
    # of the timeout itself set theirs)
    comms = [Communicator(owners[i], i, NEIGHBORS[i], timeout_sec=10.0) for i in NEIGHBORS]
    for node in owners:
        executor.add_node(node)
    spin_until(
        executor, lambda: all(c.subscriber_count == 2 for c in comms), 10.0, "communicators to discover each other"
    )
    yield owners, comms
    for c in comms:
        c.destroy()
    for node in owners:  # with them their publishers, whose history a later test's agents would get
        executor.remove_node(node)
        node.destroy_node()


def exchange_all(comms, payloads, round_number, ids=tuple(NEIGHBORS)):
    """One round among the agents ``ids`` (the others stay silent), each in its own thread."""
    results = {}

    def run(i):
        results[i] = comms[i].neighbors_exchange(
            payloads[i], NEIGHBORS[i], NEIGHBORS[i], True, round_number=round_number
        )

    threads = [threading.Thread(target=run, args=(i,)) for i in ids]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=10.0)
    assert not any(t.is_alive() for t in threads), "an exchange did not return"
    return results


def test_three_agents_exchange_positions(agents):
    _, comms = agents
    payloads = {i: np.array([float(i), 10.0 + i, 0.5]) for i in NEIGHBORS}
    for round_number in (1, 2, 3):
        results = exchange_all(comms, payloads, round_number)
        for i, received in results.items():
            assert sorted(received) == NEIGHBORS[i]
            for j, data in received.items():
                np.testing.assert_array_equal(data, payloads[j])
        payloads = {i: p + 1.0 for i, p in payloads.items()}


def test_missing_neighbour_returns_within_the_timeout(agents):
    _, comms = agents
    comms[0].timeout_sec = 0.3
    start = time.monotonic()
    received = comms[0].neighbors_exchange(np.zeros(3), [1, 2], [1, 2], round_number=50)
    assert received == {}
    assert 0.3 <= time.monotonic() - start < 5.0  # it waited, and gave up


def test_a_lost_neighbour_costs_one_timeout_and_is_heard_again(agents):
    """Wall-clock bounds with a wide gap between what is right and what is wrong: a
    timeout of 2 s, against rounds that take milliseconds."""
    _, comms = agents
    for c in comms:
        c.timeout_sec = 2.0
    payloads = {i: np.full(3, float(i)) for i in NEIGHBORS}
    start = time.monotonic()
    assert sorted(exchange_all(comms, payloads, 1, ids=(0, 1))[0]) == [1]  # agent 2 silent
    assert time.monotonic() - start >= 2.0
    assert comms[0].missing == {2}
    start = time.monotonic()
    for round_number in (2, 3):
        assert sorted(exchange_all(comms, payloads, round_number, ids=(0, 1))[0]) == [1]
    # waited for every round, the two would take 4 s
    assert time.monotonic() - start < 2.0, "a known-missing neighbour must not be waited for every round"
    heard = [sorted(exchange_all(comms, payloads, r)[0]) for r in range(4, 8)]  # agent 2 is back
    assert heard[-1] == [1, 2], heard
    assert comms[0].missing == set()


def test_wrong_shape_is_dropped_when_a_shape_is_expected(agents):
    _, comms = agents
    for c in comms:
        c.expected_shape = (3,)
        c.timeout_sec = 0.5  # agent 1's data never count: a round waits for it this long
    received = exchange_all(comms, {0: np.zeros(3), 1: np.zeros(2), 2: np.zeros(3)}, 1)
    assert sorted(received[0]) == [2]
    assert comms[0].rejected == 1


def test_old_rounds_and_malformed_data_never_reach_the_caller(agents, context):
    _, comms = agents
    rogue = Node("rogue", context=context)
    pub = rogue.create_publisher(NeighborData, NEIGHBOR_WIRE.topic(1), QOS)
    spin_until(comms[0]._executor, lambda: pub.get_subscription_count() >= 2, 10.0, "rogue publisher to match")
    bad = [
        NeighborData(sender=2, round=9, payload=[1.0, 2.0, 3.0]),  # wrong sender for agent 1's topic
        NeighborData(sender=1, round=9, payload=[float("nan"), 0.0, 0.0]),
        NeighborData(sender=1, round=9, shape=[3], payload=[1.0, 2.0]),
        NeighborData(sender=1, round=3, payload=[7.0, 7.0, 7.0]),  # older than the round asked for
    ]
    for msg in bad:
        pub.publish(msg)
    comms[0].timeout_sec = 0.5
    received = comms[0].neighbors_exchange(np.zeros(3), [1], [1], round_number=9)
    assert received == {}
    assert comms[0].rejected == 3
    rogue.destroy_node()


@pytest.fixture
def rogue_on_agent_1s_topic(agents, context):
    """A publisher on agent 1's topic, matched by both agents that hear agent 1."""
    _, comms = agents
    rogue = Node("rogue", context=context)
    pub = rogue.create_publisher(NeighborData, NEIGHBOR_WIRE.topic(1), QOS)
    spin_until(comms[0]._executor, lambda: pub.get_subscription_count() >= 2, 10.0, "rogue publisher to match")
    yield pub
    rogue.destroy_node()


def delivered(pub) -> None:
    """Every reader has acknowledged what ``pub`` published: it is queued there."""
    assert pub.wait_for_all_acked(Duration(seconds=5.0)), f"{pub.topic_name}: not delivered"


@pytest.mark.parametrize("blocking", [True, False])
def test_junk_queued_ahead_of_a_neighbours_data_does_not_hold_it_back(context, blocking):
    """A round that does not wait for a neighbour (it was missing) takes every message
    queued on its topic before it closes: executors take one message per subscription
    and wake-up, and a flood of junk must not make a healthy neighbour look absent."""
    owner = Node("owner", namespace="agent_0", context=context)
    comm = Communicator(owner, 0, [1], timeout_sec=0.3, blocking=blocking)  # nobody spins owner
    comm.expected_shape = (3,)
    pub = Node("peer", namespace="agent_1", context=context).create_publisher(NeighborData, NEIGHBOR_WIRE.topic(1), QOS)
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)

    def exchange(round_number: int, final: bool) -> dict | None:
        if blocking:
            return comm.neighbors_exchange(np.zeros(3), [1], [], round_number=round_number)
        comm.neighbors_send(np.zeros(3), [], round_number=round_number)
        return comm.round_result([1], final)

    assert exchange(1, final=True) == {}  # agent 1 silent
    assert comm.missing == {1}
    for _ in range(50):
        pub.publish(NeighborData(sender=1, round=2, payload=[1.0, 2.0]))  # wrong size
    pub.publish(NeighborData(sender=1, round=2, payload=[1.0, 2.0, 3.0]))
    delivered(pub)
    received = exchange(2, final=False)
    np.testing.assert_array_equal(received[1], [1.0, 2.0, 3.0])
    assert comm.rejected == 50
    comm.destroy()


def test_data_from_a_round_far_ahead_is_dropped_not_taken_as_the_newest(agents, rogue_on_agent_1s_topic):
    """Taken as the newest, one message from the far future would make every true message
    after it look out of date."""
    _, comms = agents
    comms[0].max_round_lead = 10
    rogue_on_agent_1s_topic.publish(NeighborData(sender=1, round=10**9, payload=[5.0, 5.0, 5.0]))
    delivered(rogue_on_agent_1s_topic)
    payloads = {i: np.full(3, float(i)) for i in NEIGHBORS}
    for round_number in (1, 2):
        received = exchange_all(comms, payloads, round_number)[0]
        np.testing.assert_array_equal(received[1], payloads[1])
    assert comms[0].rejected == 1


def test_an_optimisation_round_with_a_malformed_basis_is_dropped_and_counted(context, executor):
    """OptimizationData on /agent_j/optimization: its header reaches the owner, and a
    payload the law calls malformed (a basis with a repeated column), or NaN, is dropped."""
    from choirbot_interfaces.msg import OptimizationData

    from choirbot.communicator import OPTIMIZATION_WIRE
    from choirbot.core.simplex import basis_problem

    owner = Node("owner", namespace="agent_0", context=context)
    comm = Communicator(owner, 0, [1], timeout_sec=0.5, wire=OPTIMIZATION_WIRE, blocking=False)
    comm.expected_shape, comm.payload_problem = (3, 2), lambda basis: basis_problem(2, basis)
    rogue = Node("rogue", context=context)
    pub = rogue.create_publisher(OptimizationData, OPTIMIZATION_WIRE.topic(1), QOS)
    executor.add_node(owner)
    spin_until(executor, lambda: pub.get_subscription_count() >= 1, 10.0, "the publisher to match")
    good = [0.0, 0.0, 1.0, 0.0, 3.0, 2.5]  # columns 0, 1, 3 of a 2-robot assignment, and their costs
    for payload in ([0.0, 0.0, 0.0, 0.0, 3.0, 2.5], [0.0, 0.0, 1.0, 0.0, 3.0, float("nan")], good):
        pub.publish(OptimizationData(sender=1, solve=2, start=4, round=5, newest=3, shape=[3, 2], payload=payload))
    spin_until(executor, lambda: 1 in comm.heard, 10.0, "the well-formed round")
    comm.neighbors_send(np.zeros((3, 2)), [], True, round_number=5, header=(0, 3, 4))
    received = comm.round_result([1], final=True)
    np.testing.assert_array_equal(received[1], np.reshape(good, (3, 2)))
    assert comm.header(1) == (2, 3, 4) and comm.rejected == 2  # (its solve, the newest, that one's start)
    comm.destroy()
    rogue.destroy_node()
    owner.destroy_node()

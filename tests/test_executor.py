"""LeanExecutor serves what rclpy's SingleThreadedExecutor serves, on real DDS."""

import pytest
from conftest import spin_until
from geometry_msgs.msg import Vector3
from rclpy.clock import Clock, ClockType
from std_srvs.srv import Trigger

from choirbot.executor import LeanExecutor
from choirbot.node import LeanNode


@pytest.fixture
def lean(context):
    ex = LeanExecutor(context=context)
    yield ex
    ex.shutdown(timeout_sec=0)


def test_subscriptions_timers_services_and_clients_are_served(context, lean):
    node = LeanNode("lean_test", context=context)
    lean.add_node(node)
    received, ticks = [], []
    node.create_subscription(Vector3, "lean_topic", received.append, 10)
    pub = node.create_publisher(Vector3, "lean_topic", 10)
    node.create_timer(0.01, lambda: ticks.append(1), clock=Clock(clock_type=ClockType.STEADY_TIME))
    node.create_service(Trigger, "lean_service", lambda req, res: Trigger.Response(success=True, message="hi"))
    client = node.create_client(Trigger, "lean_service")
    spin_until(lean, lambda: pub.get_subscription_count() > 0 and client.service_is_ready(), 10.0, "matching")
    pub.publish(Vector3(x=1.5))
    future = client.call_async(Trigger.Request())
    spin_until(lean, lambda: received and future.done() and len(ticks) >= 3, 10.0, "every kind of callback")
    assert received[0].x == 1.5
    assert future.result().message == "hi"
    node.destroy_node()


def test_a_subscription_created_while_spinning_is_served(context, lean):
    node = LeanNode("lean_late", context=context)
    lean.add_node(node)
    pub = node.create_publisher(Vector3, "lean_late_topic", 10)
    lean.spin_once(timeout_sec=0.05)  # the wait set is built without the subscription
    received = []
    node.create_subscription(Vector3, "lean_late_topic", received.append, 10)
    spin_until(lean, lambda: pub.get_subscription_count() > 0, 10.0, "matching")
    pub.publish(Vector3(y=2.0))
    spin_until(lean, lambda: received, 10.0, "the late subscription's message")
    assert received[0].y == 2.0
    node.destroy_node()


def test_nodes_with_waitables_are_refused(context):
    from rclpy.node import Node

    node = Node("with_event_handlers", context=context)
    node.create_publisher(Vector3, "x", 10)  # rclpy's default QoS-event handlers are waitables
    assert not LeanExecutor.supports(node)
    assert LeanExecutor.supports(LeanNode("without", context=context))


def test_spin_ready_empties_every_queue_without_waiting(context, lean):
    """rclpy's spin_once(timeout_sec=0) runs one callback at most, then times out."""
    from rclpy.duration import Duration

    node = LeanNode("lean_drain", context=context)
    lean.add_node(node)
    received: list = []
    for topic in ("lean_a", "lean_b"):
        node.create_subscription(Vector3, topic, received.append, 100)
    pubs = [node.create_publisher(Vector3, topic, 100) for topic in ("lean_a", "lean_b")]
    spin_until(lean, lambda: all(p.get_subscription_count() for p in pubs), 10.0, "matching")
    for k in range(30):
        for pub in pubs:
            pub.publish(Vector3(x=float(k)))
    assert all(pub.wait_for_all_acked(Duration(seconds=5.0)) for pub in pubs)
    assert lean.spin_ready(max_passes=100) == 60
    assert len(received) == 60
    assert lean.spin_ready(max_passes=100) == 0  # nothing left, and nothing waited for
    node.destroy_node()

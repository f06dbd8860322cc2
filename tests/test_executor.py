"""LeanExecutor serves what rclpy's SingleThreadedExecutor serves, on real DDS."""

import pytest
from conftest import spin_until
from geometry_msgs.msg import Vector3
from rclpy.clock import Clock, ClockType
from std_srvs.srv import Trigger

from choirbot.ros.executor import LeanExecutor
from choirbot.ros.node import LeanNode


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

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


def test_services_are_served_while_messages_keep_it_busy_and_when_it_is_idle(context, lean):
    """Services join the wait set only every SERVICE_POLL_SEC: a request is answered
    both while every wake-up brings a message (a lockstep run) and while spin_once()
    would otherwise block for ever."""
    node = LeanNode("lean_busy", context=context)
    lean.add_node(node)
    pub = node.create_publisher(Vector3, "busy_topic", 10)
    received = []
    node.create_subscription(Vector3, "busy_topic", lambda msg: (received.append(msg), pub.publish(msg)), 10)
    node.create_service(Trigger, "busy_service", lambda req, res: Trigger.Response(success=True))
    client = node.create_client(Trigger, "busy_service")
    spin_until(lean, lambda: pub.get_subscription_count() > 0 and client.service_is_ready(), 10.0, "matching")
    pub.publish(Vector3())  # each message's callback publishes the next: never idle
    future = client.call_async(Trigger.Request())
    spin_until(lean, future.done, 10.0, "the service, while busy")
    assert future.result().success and len(received) > 1
    node.destroy_subscription(next(iter(node.subscriptions)))
    future = client.call_async(Trigger.Request())
    for _ in range(100):  # no timeout: it returns once the request is in
        lean.spin_once()
        if future.done():
            break
    assert future.done() and future.result().success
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


def test_qos_event_handlers_are_served_and_other_waitables_refused(context):
    """A team reader's liveliness events come through the lean executor: its writer
    alive once matched, not alive once destroyed."""
    from rclpy.node import Node
    from rclpy.waitable import Waitable

    from choirbot.ros.qos import TEAM_QOS, Liveliness

    reader_node, writer_node = LeanNode("reader", context=context), LeanNode("writer", context=context)
    liveliness = Liveliness(reader_node)
    liveliness.subscribe("w", lambda callbacks: reader_node.create_subscription(
        Vector3, "lively", lambda _: None, TEAM_QOS, event_callbacks=callbacks))  # fmt: skip
    assert LeanExecutor.supports(reader_node) and not liveliness.alive("w")
    executor = LeanExecutor(context=context)
    for node in (reader_node, writer_node):
        executor.add_node(node)
    writer = writer_node.create_publisher(Vector3, "lively", TEAM_QOS)
    writer.publish(Vector3())
    spin_until(executor, lambda: liveliness._asserted.get("w"), 10.0, "the liveliness event")  # not the graph's
    assert liveliness.alive("w")
    writer_node.destroy_publisher(writer)
    spin_until(executor, lambda: not liveliness.alive("w"), 10.0, "the writer gone")

    class Other(Waitable):  # an action's, say
        pass

    node = Node("with_another_waitable", context=context)
    node.add_waitable(Other(node.default_callback_group))
    assert not LeanExecutor.supports(node)

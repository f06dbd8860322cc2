"""The vendored crazyflie_interfaces (vendor/crazyflie_interfaces): Crazyswarm2's types,
upstream's definitions, built by pip, carried over real DDS between rclpy nodes."""

from conftest import spin_until
from crazyflie_interfaces.msg import FullState
from crazyflie_interfaces.srv import GoTo, Land, Takeoff
from rclpy.node import Node


def test_crazyswarm2s_services_and_setpoints_cross_dds(context, executor):
    server, client = Node("cf_server", context=context), Node("cf_client", context=context)
    asked = []
    server.create_service(Takeoff, "/cf0/takeoff", lambda req, res: asked.append(("takeoff", req.height)) or res)
    server.create_service(Land, "/all/land", lambda req, res: asked.append(("land", req.duration.sec)) or res)
    heard = []
    server.create_subscription(FullState, "/cf0/cmd_full_state", heard.append, 10)
    publisher = client.create_publisher(FullState, "/cf0/cmd_full_state", 10)
    takeoff, land = client.create_client(Takeoff, "/cf0/takeoff"), client.create_client(Land, "/all/land")
    for node in (server, client):
        executor.add_node(node)
    spin_until(executor, lambda: takeoff.service_is_ready() and land.service_is_ready(), 10)
    done = [takeoff.call_async(Takeoff.Request(group_mask=0, height=0.5)), land.call_async(Land.Request())]
    setpoint = FullState()
    setpoint.pose.position.z, setpoint.twist.linear.x, setpoint.acc.z = 0.5, 0.2, -0.1
    spin_until(executor, lambda: all(f.done() for f in done), 10)
    spin_until(executor, lambda: publisher.publish(setpoint) or heard, 10)
    assert sorted(asked) == [("land", 0), ("takeoff", 0.5)]
    assert (heard[0].pose.position.z, heard[0].twist.linear.x, heard[0].acc.z) == (0.5, 0.2, -0.1)
    assert GoTo.Request.get_fields_and_field_types() == {
        "group_mask": "uint8", "relative": "boolean", "goal": "geometry_msgs/Point", "yaw": "float",
        "duration": "builtin_interfaces/Duration"}  # fmt: skip
    for node in (server, client):
        node.destroy_node()

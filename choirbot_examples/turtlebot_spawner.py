"""``choirbot_turtlebot_spawner``: add one TurtleBot3 to the running simulator.

Parameters as in the seed: ``namespace`` (string) and ``position`` (list of 2 or 3
floats, m), plus ``yaw`` (rad, 0.0) and ``timeout_sec`` (30.0, how long to wait for
the simulator). Exits 0 once the robot exists, 1 if the simulator refused or never
answered.
"""

import os
import sys

import rclpy
from choirbot_interfaces.srv import SpawnRobot
from rclpy.node import Node
from rclpy.parameter import Parameter

from choirbot.errors import ParameterError
from choirbot.ros.params import declare
from choirbot.ros.qos import use_toolbox_dds_profile

SERVICE = "/spawn_robot"


def spawn(node: Node) -> bool:
    """Call the spawn service with the node's parameters; True on success."""
    namespace = declare(node, "namespace", Parameter.Type.STRING, "namespace of the new robot")
    position = declare(node, "position", Parameter.Type.DOUBLE_ARRAY, "initial position [x, y(, z)] (m)")
    yaw = declare(node, "yaw", 0.0, "initial heading (rad)")
    timeout = declare(node, "timeout_sec", 30.0, "how long to wait for the simulator (s)")
    if len(position) not in (2, 3):
        raise ParameterError(f"parameter 'position' must hold 2 or 3 floats, got {list(position)}")
    client = node.create_client(SpawnRobot, SERVICE)
    if not client.wait_for_service(timeout_sec=timeout):
        node.get_logger().error(f"no simulator offers {SERVICE} after {timeout:g} s")
        return False
    request = SpawnRobot.Request(robot_namespace=namespace, x=position[0], y=position[1], yaw=yaw)
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    response = future.result()
    if response is None:
        node.get_logger().error(f"{SERVICE} did not answer within {timeout:g} s")
        return False
    log = node.get_logger().info if response.success else node.get_logger().error
    log(response.message)
    return response.success


def main(args: list[str] | None = None) -> int:
    use_toolbox_dds_profile(os.environ)
    rclpy.init(args=args)
    node = Node("entity_spawner")
    try:
        return 0 if spawn(node) else 1
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())

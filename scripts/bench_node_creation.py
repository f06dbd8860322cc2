#!/usr/bin/env python3
"""What creating the N-th node costs in a process that already holds N - 1.

Creates nodes of seven endpoints each (an agent's guidance: three neighbours'
subscriptions, its own data, its velocity, its odometry), one after another, in one
process on a DDS domain of its own, and prints the milliseconds per node of each
hundred; with ``--no-rosout`` the nodes have no /rosout publisher, with
``--parameter-services`` they have their parameter services (as large teams' nodes do
not). The time per node
grows with the nodes already there (Fast DDS pairs every new endpoint with every local
one, and rmw republishes the participant's whole graph per endpoint): what makes a
team's start-up grow with its square (docs/speed.md, large teams).
"""

from __future__ import annotations

import argparse
import os
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--nodes", type=int, default=600)
    parser.add_argument("--no-rosout", action="store_true", help="nodes without a /rosout publisher")
    parser.add_argument("--parameter-services", action="store_true", help="nodes with them (12 more endpoints)")
    args = parser.parse_args()
    from choirbot.ros.node import PARAMETER_SERVICES_VARIABLE

    os.environ[PARAMETER_SERVICES_VARIABLE] = "1" if args.parameter_services else "0"
    from choirbot.runner.isolation import claim_domain, isolated_env

    domain = claim_domain()
    os.environ.update(isolated_env(domain.domain_id))
    import rclpy
    from geometry_msgs.msg import Vector3

    from choirbot.communicator import NEIGHBOR_WIRE
    from choirbot.core.naming import agent_namespace
    from choirbot.ros.node import LeanNode

    rclpy.init()
    nodes, started = [], time.perf_counter()
    for k in range(args.nodes):
        node = LeanNode("guidance", namespace=f"/{agent_namespace(k)}", enable_rosout=not args.no_rosout)
        for j in range(1, 4):
            node.create_subscription(Vector3, NEIGHBOR_WIRE.topic(k + j), lambda msg: None, 10)
        node.create_publisher(Vector3, "communicator", 10)
        node.create_publisher(Vector3, "velocity", 10)
        node.create_subscription(Vector3, "odom", lambda msg: None, 10)
        nodes.append(node)
        if (k + 1) % 100 == 0:
            print(f"{k + 1} nodes: {(time.perf_counter() - started) * 10:.1f} ms per node of the last 100", flush=True)
            started = time.perf_counter()
    rclpy.try_shutdown()
    domain.release()


if __name__ == "__main__":
    main()

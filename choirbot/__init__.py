"""choirbot: distributed control of robot teams over ROS 2 (ChoiRbot's API, pip-installable).

Layers, each a subpackage: ``core`` (numpy: laws, graphs, robots, metrics, scenarios;
no rclpy), ``ros`` (what every node shares), ``guidance``, ``controller`` and
``communicator`` (ChoiRbot's public API), ``runner`` (what replaces ``ros2 launch``),
``cli`` (the ``choirbot`` command). ``Pose`` is loaded lazily so that importing the
core stays ROS-free.
"""

from typing import Any

__all__ = ["Pose"]


def __getattr__(name: str) -> Any:
    if name == "Pose":
        from choirbot.ros.pose import Pose

        return Pose
    raise AttributeError(f"module 'choirbot' has no attribute {name!r}")

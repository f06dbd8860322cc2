"""choirbot: distributed control of robot teams over ROS 2 (ChoiRbot's API, pip-installable).

The numpy core (``formation``, ``unicycle``, ``metrics``, ``integrators``, ``scenario``)
imports no rclpy; ``Pose`` is loaded lazily so that importing the core stays ROS-free.
"""

from typing import Any

__all__ = ["Pose"]


def __getattr__(name: str) -> Any:
    if name == "Pose":
        from choirbot.ros.pose import Pose

        return Pose
    raise AttributeError(f"module 'choirbot' has no attribute {name!r}")

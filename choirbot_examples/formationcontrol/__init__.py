"""Distance-based formation control of TurtleBot3s (the seed's flagship)."""

from choirbot.controller import UnicycleVelocityController
from choirbot.guidance import FormationControlGuidance

#: The seed's settings; the ROS parameters ``update_frequency`` and ``gain`` override them.
FREQUENCY_HZ = 100.0
GAIN = 0.1


def make_guidance(**node_kwargs) -> FormationControlGuidance:
    return FormationControlGuidance(FREQUENCY_HZ, GAIN, "pubsub", "odom", **node_kwargs)


def make_controller(**node_kwargs) -> UnicycleVelocityController:
    return UnicycleVelocityController("pubsub", "odom", **node_kwargs)

"""Guidance level: per-agent nodes that compute what the robot should do."""

from choirbot.guidance.distributed_control import DistributedControlGuidance, FormationControlGuidance
from choirbot.guidance.guidance import Guidance

__all__ = ["DistributedControlGuidance", "FormationControlGuidance", "Guidance"]

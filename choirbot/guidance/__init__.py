"""Guidance level: per-agent nodes that compute what the robot should do."""

from .distributed_control import DistributedControlGuidance, FormationControlGuidance
from .guidance import Guidance

__all__ = ["DistributedControlGuidance", "FormationControlGuidance", "Guidance"]

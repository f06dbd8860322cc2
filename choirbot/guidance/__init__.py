"""Guidance level: per-agent nodes that compute what the robot should do.

A law subclasses :class:`DistributedControlGuidance` (or, solving a problem with its
neighbours, :class:`OptimizationGuidance`), declares its parameters as
:class:`LawParameter` attributes and, optionally, how it is judged (:class:`Convergence`).
"""

from choirbot.core.metrics import Convergence
from choirbot.core.parameters import LawParameter
from choirbot.guidance.aggregative import AggregativeGuidance
from choirbot.guidance.bearing import BearingFormationGuidance
from choirbot.guidance.containment import ContainmentGuidance
from choirbot.guidance.distributed_control import DistributedControlGuidance
from choirbot.guidance.formation import FormationControlGuidance
from choirbot.guidance.go_to_goal import GoToGoalGuidance
from choirbot.guidance.guidance import Guidance
from choirbot.guidance.leader_follower import LeaderFollowerGuidance
from choirbot.guidance.mpc import MpcGuidance
from choirbot.guidance.optimization import OptimizationGuidance
from choirbot.guidance.task_assignment import TaskAssignmentGuidance

__all__ = [
    "AggregativeGuidance",
    "BearingFormationGuidance",
    "ContainmentGuidance",
    "Convergence",
    "DistributedControlGuidance",
    "FormationControlGuidance",
    "GoToGoalGuidance",
    "Guidance",
    "LawParameter",
    "LeaderFollowerGuidance",
    "MpcGuidance",
    "OptimizationGuidance",
    "TaskAssignmentGuidance",
]

"""Guidance level: per-agent nodes that compute what the robot should do.

A law subclasses :class:`DistributedControlGuidance` (or, solving a problem with its
neighbours, :class:`OptimizationGuidance`), declares its parameters as
:class:`LawParameter` attributes and, optionally, how it is judged (:class:`Convergence`).

Each name is imported from its module when first used: a process that runs the
formation law does not load the MPC's solvers (a third of a second at every start).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_HOMES = {
    "AggregativeGuidance": "choirbot.guidance.aggregative",
    "BearingFormationGuidance": "choirbot.guidance.bearing",
    "ContainmentGuidance": "choirbot.guidance.containment",
    "Convergence": "choirbot.core.metrics",
    "DisplacementFormationGuidance": "choirbot.guidance.displacement",
    "DistributedControlGuidance": "choirbot.guidance.distributed_control",
    "FormationControlGuidance": "choirbot.guidance.formation",
    "GoToGoalGuidance": "choirbot.guidance.go_to_goal",
    "Guidance": "choirbot.guidance.guidance",
    "LawParameter": "choirbot.core.parameters",
    "LeaderFollowerGuidance": "choirbot.guidance.leader_follower",
    "MpcGuidance": "choirbot.guidance.mpc",
    "OptimizationGuidance": "choirbot.guidance.optimization",
    "TaskAssignmentGuidance": "choirbot.guidance.task_assignment",
}
__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        value = globals()[name] = getattr(import_module(_HOMES[name]), name)  # once
        return value
    raise AttributeError(f"module 'choirbot.guidance' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__

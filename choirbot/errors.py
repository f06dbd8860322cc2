"""Exceptions of the toolbox, each raised with the offending name and value."""


class ChoirbotError(Exception):
    """Base class: every error the toolbox raises on purpose."""


class ScenarioError(ChoirbotError, ValueError):
    """Raised when a scenario (graph, distances, poses, gains, rates) is inconsistent."""


class ParameterError(ChoirbotError, ValueError):
    """Raised when a node's ROS parameter is missing or has the wrong type or value."""

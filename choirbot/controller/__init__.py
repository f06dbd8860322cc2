"""Controller level: per-agent nodes that turn guidance inputs into robot commands."""

from .controller import Controller, UnicycleVelocityController

__all__ = ["Controller", "UnicycleVelocityController"]

"""Controller level: per-agent nodes that turn guidance inputs into robot commands."""

from choirbot.controller.controller import Controller, UnicycleVelocityController

__all__ = ["Controller", "UnicycleVelocityController"]

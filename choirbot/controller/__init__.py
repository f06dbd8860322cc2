"""Controller level: per-agent nodes that turn guidance inputs into robot commands."""

from choirbot.controller.controller import Controller, PairedVelocityController, UnicycleVelocityController
from choirbot.controller.full_state import FullStateController

__all__ = ["Controller", "FullStateController", "PairedVelocityController", "UnicycleVelocityController"]

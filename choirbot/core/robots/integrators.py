"""ChoiRbot's SingleIntegrator and DoubleIntegrator, with limits a lab robot has: each
takes its law's input itself, a ``geometry_msgs/Vector3`` in the world frame."""

from __future__ import annotations

from choirbot.core.robots.model import RobotModel

#: Both move exactly as commanded, in the integrator world.
INTEGRATOR_WORLDS = {"integrator": "sim_bridge.world:IntegratorWorld"}

SINGLE_INTEGRATOR = RobotModel(
    "single_integrator",
    input="velocity",
    command_topic="velocity",
    max_speed=1.0,
    footprint_radius=0.1,
    worlds=INTEGRATOR_WORLDS,
)

DOUBLE_INTEGRATOR = RobotModel(
    "double_integrator",
    input="acceleration",
    command_topic="acceleration",
    max_speed=1.0,
    max_acceleration=1.0,
    footprint_radius=0.1,
    worlds=INTEGRATOR_WORLDS,
    watchdog=None,  # a zero acceleration does not stop it
)

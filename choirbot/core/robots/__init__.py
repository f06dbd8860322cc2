"""Robot models (:class:`RobotModel`): the toolbox's own, an installed package's, or a
user's file's, named in a scenario as its law is.

``robot: turtlebot3_burger`` names a registered model: the toolbox's own
(:data:`ROBOTS`), or one an installed package registers in the entry point group
:data:`ENTRY_POINT_GROUP`. ``robot: my_robots:Omni`` (or ``my_robots.py:Omni``) names a
:class:`RobotModel` in a module next to the scenario file, or installed
(:mod:`choirbot.core.references`); docs/writing-a-robot.md shows one.
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points
from pathlib import Path

from choirbot.core.references import load_reference
from choirbot.core.robots.flyer import CRAZYFLIE, CRAZYSWARM_POSE_RATE_HZ, FlyingModel
from choirbot.core.robots.integrators import DOUBLE_INTEGRATOR, SINGLE_INTEGRATOR
from choirbot.core.robots.model import (
    EXACT_MODES,
    NOMINAL_SUFFIX,
    WATCHDOG_TIMEOUT_S,
    WATCHED_SUFFIX,
    RobotModel,
)
from choirbot.core.robots.turtlebot3 import REAL_TURTLEBOT3, TURTLEBOT3_BURGER, WheeledModel
from choirbot.errors import ScenarioError

__all__ = [
    "CRAZYFLIE",
    "CRAZYSWARM_POSE_RATE_HZ",
    "DOUBLE_INTEGRATOR",
    "ENTRY_POINT_GROUP",
    "EXACT_MODES",
    "NOMINAL_SUFFIX",
    "REAL_TURTLEBOT3",
    "ROBOTS",
    "SINGLE_INTEGRATOR",
    "TURTLEBOT3_BURGER",
    "WATCHDOG_TIMEOUT_S",
    "WATCHED_SUFFIX",
    "FlyingModel",
    "RobotModel",
    "WheeledModel",
    "registered",
    "robot_model",
]  # fmt: skip

#: The toolbox's own models, by name.
ROBOTS: dict[str, RobotModel] = {
    model.name: model for model in (TURTLEBOT3_BURGER, SINGLE_INTEGRATOR, CRAZYFLIE, DOUBLE_INTEGRATOR)
}
#: The entry point group in which an installed package registers its models
#: (``entry_points={"choirbot.robots": ["omni = my_robots:OMNI"]}``).
ENTRY_POINT_GROUP = "choirbot.robots"


def registered() -> list[str]:
    """The names a scenario's ``robot`` may give: the toolbox's models and the installed ones."""
    return sorted({*ROBOTS, *(e.name for e in entry_points(group=ENTRY_POINT_GROUP))})


def robot_model(reference: str, folder: Path | None = None) -> tuple[RobotModel, str]:
    """The model a scenario's ``robot`` names, and the reference to save for it (a
    file's absolute path: every process of the run finds the same model).

    :raises ScenarioError: for a name nobody registered, a reference that cannot be
        loaded, or what is no :class:`RobotModel`, or one whose fields do not hold.
    """
    if not isinstance(reference, str):
        raise ScenarioError(f"robot must be one of {registered()}, or a module:Name reference to a RobotModel "
                            f"(docs/writing-a-robot.md), got {reference!r}")  # fmt: skip
    return _robot_model(reference, folder)


@cache  # a scenario asks for its model often; a file's is loaded once
def _robot_model(reference: str, folder: Path | None) -> tuple[RobotModel, str]:
    if reference in ROBOTS:
        return ROBOTS[reference], reference
    if ":" in reference:
        model, saved = load_reference(reference, folder, "robot")
    else:
        found = [e for e in entry_points(group=ENTRY_POINT_GROUP) if e.name == reference]
        if not found:
            raise ScenarioError(f"robot must be one of {registered()}, or a module:Name reference to a "
                                f"RobotModel (docs/writing-a-robot.md), got {reference!r}")  # fmt: skip
        model, saved = _loaded(found[0]), reference
    if not isinstance(model, RobotModel):
        what = f"the class {model.__name__}" if isinstance(model, type) else f"a {type(model).__name__}"
        hint = " (name a model: an instance of it)" if isinstance(model, type) and issubclass(model, RobotModel) else ""
        raise ScenarioError(f"robot {reference!r} is {what}, not a choirbot.core.robots.RobotModel{hint}")
    model.check()
    return model, saved


def _loaded(entry) -> object:
    try:
        return entry.load()
    except Exception as exc:  # noqa: BLE001 - an installed package's module may raise anything: name it
        raise ScenarioError(f"robot {entry.name!r} ({entry.value}, registered by an installed package): "
                            f"loading it failed: {type(exc).__name__}: {exc}") from None  # fmt: skip

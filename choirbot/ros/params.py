"""Typed ROS parameters that fail with a clear message instead of a deep traceback."""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from choirbot.core.parameters import LawParameter, law_parameters
from choirbot.core.robots import TURTLEBOT3_BURGER, RobotModel, robot_model
from choirbot.errors import ParameterError, ScenarioError

_TYPE_NAMES = {
    Parameter.Type.BOOL: "a bool",
    Parameter.Type.INTEGER: "an integer",
    Parameter.Type.DOUBLE: "a float",
    Parameter.Type.STRING: "a string",
    Parameter.Type.INTEGER_ARRAY: "a list of integers",
    Parameter.Type.DOUBLE_ARRAY: "a list of floats (write 3.0, not 3)",
    Parameter.Type.STRING_ARRAY: "a list of strings",
}


def declare(
    node: Node,
    name: str,
    type_or_default: Any,
    description: str,
    *,
    read_only: bool = True,
) -> Any:
    """Declare one parameter and return its value.

    :param type_or_default: a :class:`Parameter.Type` for a required parameter, or a
        typed default value for an optional one.
    :raises ParameterError: when a required parameter is missing or any has the wrong
        type; the message names the node, the parameter and what was expected.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    required = isinstance(type_or_default, Parameter.Type)
    expected = type_or_default if required else Parameter.Type.from_parameter_value(type_or_default)
    where = f"{node.get_fully_qualified_name()}: parameter '{name}' ({description})"
    try:
        node.declare_parameter(name, type_or_default, descriptor)
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        # ROS 2 cannot type an empty list: in a parameter file, rcl reads one as no value
        empty = " (an empty list in a parameter file reads as none)" if expected in _ARRAYS else ""
        raise ParameterError(f"{where} is missing{empty}; it must be {_TYPE_NAMES[expected]}") from None
    except InvalidParameterTypeException:
        given = getattr(node, "_parameter_overrides", {}).get(name)  # what was given, for the message
        if given is not None and expected in _ARRAYS and given.value is not None and not len(given.value):
            # given in code, rclpy types an empty list as a byte array: take it as an empty list
            descriptor.dynamic_typing = True
            node.declare_parameter(name, None, descriptor)
            return []
        got = f"{given.value!r} ({given.type_.name.lower()})" if given is not None else "another type"
        raise ParameterError(f"{where} must be {_TYPE_NAMES[expected]}, got {got}") from None


def declare_robot(node: Node) -> RobotModel:
    """The node's ROS parameter ``robot``: the robot model (``turtlebot3_burger`` by
    default; a registered name or a ``module:Name`` reference,
    :func:`choirbot.core.robots.robot_model`).

    :raises ParameterError: for a model that cannot be found or used.
    """
    robot = declare(node, "robot", TURTLEBOT3_BURGER.name, "robot model: a registered name, or module:Name")
    try:
        return robot_model(robot)[0]
    except ScenarioError as exc:
        raise ParameterError(f"{node.get_fully_qualified_name()}: parameter 'robot': {exc}") from None


def require_positive(node: Node, name: str, value: float) -> float:
    """:raises ParameterError: unless ``value`` is a positive finite number."""
    if not value > 0 or value == float("inf"):
        raise ParameterError(f"{node.get_fully_qualified_name()}: parameter '{name}' must be positive, got {value}")
    return value


def declare_positive(node: Node, name: str, default: float, description: str) -> float:
    """Declare parameter ``name`` (``default``, ``description``: :func:`declare`), which
    must be a positive number, and return its value.

    :raises ParameterError: unless it is (:func:`require_positive`)."""
    return require_positive(node, name, declare(node, name, default, description))


def require_non_negative(node: Node, name: str, value: float, zero: str) -> float:
    """:raises ParameterError: unless ``value`` is 0 (which means ``zero``) or a positive
    finite number."""
    if not (value >= 0 and value != float("inf")):
        raise ParameterError(
            f"{node.get_fully_qualified_name()}: parameter '{name}' must be 0 ({zero}) or positive, got {value}"
        )
    return value


_ARRAYS = (Parameter.Type.INTEGER_ARRAY, Parameter.Type.DOUBLE_ARRAY, Parameter.Type.STRING_ARRAY)

_KIND_TYPES = {
    "float": Parameter.Type.DOUBLE,
    "int": Parameter.Type.INTEGER,
    "bool": Parameter.Type.BOOL,
    "str": Parameter.Type.STRING,
    "floats": Parameter.Type.DOUBLE_ARRAY,
    "matrix": Parameter.Type.DOUBLE_ARRAY,
}


def declare_law_parameters(node: Node, defaults: Mapping[str, Any] | None = None) -> None:
    """Declare every :class:`~choirbot.core.parameters.LawParameter` of the node's class
    as a ROS parameter and set the attribute of that name to its value (arrays for lists
    of floats and matrices). Call it once the node's own attributes are set: a law's
    parameter may not take one of their names.

    :param defaults: defaults that replace the class's (a constructor's arguments).
    :raises ParameterError: for a missing, ill-typed, ill-shaped or non-positive value.
    """
    defaults = defaults or {}
    for name, spec in law_parameters(type(node)).items():
        if name in vars(node) or not isinstance(inspect.getattr_static(type(node), name), LawParameter):
            raise ParameterError(
                f"{node.get_fully_qualified_name()}: the law's parameter '{name}' has the name of one of the "
                f"node's own attributes ({type(node).__name__}.{name}): rename it"
            )
        default = defaults.get(name, spec.default)
        raw = declare(
            node,
            name,
            _KIND_TYPES[spec.kind] if default is None else spec.ros_value(default, name),
            spec.description,
            read_only=True,
        )
        where = f"{node.get_fully_qualified_name()}: parameter '{name}'"
        if spec.kind == "matrix" and spec.matrix_columns(len(raw)) is None:
            raise ParameterError(f"{where} must be {spec.shape_words}, flattened: got {len(raw)} values")
        value = spec.from_ros(raw)
        if spec.positive and not (np.all(np.asarray(value) > 0) and np.all(np.isfinite(value))):
            raise ParameterError(f"{where} must be positive, got {raw}")
        setattr(node, name, value)

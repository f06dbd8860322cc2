"""Typed ROS parameters that fail with a clear message instead of a deep traceback."""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from choirbot.errors import ParameterError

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
    read_only: bool = False,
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
        raise ParameterError(f"{where} is missing; it must be {_TYPE_NAMES[expected]}") from None
    except InvalidParameterTypeException:
        value = getattr(node, "_parameter_overrides", {}).get(name)  # what was given, for the message
        got = f"{value.value!r} ({value.type_.name.lower()})" if value is not None else "another type"
        raise ParameterError(f"{where} must be {_TYPE_NAMES[expected]}, got {got}") from None


def require_positive(node: Node, name: str, value: float) -> float:
    """:raises ParameterError: unless ``value`` is a positive finite number."""
    if not value > 0 or value == float("inf"):
        raise ParameterError(f"{node.get_fully_qualified_name()}: parameter '{name}' must be positive, got {value}")
    return value

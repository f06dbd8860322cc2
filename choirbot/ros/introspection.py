"""What ``ros2 topic`` and ``ros2 node`` do, with plain rclpy (ros2cli has no wheels).

Graph queries, message types by name, QoS matched to the publishers, messages as
plain data, and the statistics of ``hz`` and ``bw``.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from choirbot.errors import ChoirbotError


class IntrospectionError(ChoirbotError):
    """Raised when a topic or type asked for does not exist."""


def message_class(type_name: str) -> type:
    """``geometry_msgs/msg/Twist`` (or ``geometry_msgs/Twist``) -> the message class."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise IntrospectionError(f"not a message type: {type_name!r} (expected e.g. geometry_msgs/msg/Twist)")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        raise IntrospectionError(f"unknown message type {type_name!r}: is its package installed?") from None


def topic_type(node: Node, topic: str) -> str:
    """The type of a topic as the graph knows it."""
    for name, types in node.get_topic_names_and_types():
        if name == topic:
            return types[0]
    raise IntrospectionError(f"topic {topic!r} does not appear to be published yet")


def matching_qos(node: Node, topic: str, depth: int = 100) -> QoSProfile:
    """A subscription QoS that every current publisher of ``topic`` can serve.

    Reliable only if all publishers are, transient-local only if all are (as ros2cli does).
    """
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def message_to_data(msg: Any) -> Any:
    """A message as nested dicts and lists, in field order (for YAML output)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_data(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, np.ndarray)) or type(msg).__name__ == "array":
        return [message_to_data(v) for v in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg


def rate_stats(stamps_sec: Sequence[float]) -> dict[str, float]:
    """``ros2 topic hz`` statistics of arrival times (s): rate, min, max, std dev of the periods."""
    periods = np.diff(np.asarray(stamps_sec, dtype=float))
    if len(periods) == 0 or periods.mean() <= 0:
        raise IntrospectionError("need at least two messages at different times for a rate")
    return {
        "rate": 1.0 / periods.mean(),
        "min": float(periods.min()),
        "max": float(periods.max()),
        "std_dev": float(periods.std()),
        "window": len(periods),
    }


def bandwidth_stats(stamps_sec: Sequence[float], sizes_bytes: Sequence[int]) -> dict[str, float]:
    """``ros2 topic bw`` statistics: bytes per second over the window, and message sizes."""
    stamps = np.asarray(stamps_sec, dtype=float)
    sizes = np.asarray(sizes_bytes, dtype=float)
    span = stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0
    if span <= 0:
        raise IntrospectionError("need at least two messages at different times for a bandwidth")
    return {
        "bytes_per_sec": float(sizes[1:].sum() / span),
        "mean": float(sizes.mean()),
        "min": float(sizes.min()),
        "max": float(sizes.max()),
        "window": len(sizes),
    }


def human_bytes(value: float) -> str:
    for unit in ("B", "KB", "MB"):
        if value < 1000 or unit == "MB":
            return f"{value:.2f} {unit}"
        value /= 1000
    return f"{value:.2f} MB"

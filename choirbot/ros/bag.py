"""Record topics to MCAP as ``ros2 bag record -s mcap`` does, and summarise a bag.

Messages are written as they arrive on the wire (CDR, from raw subscriptions), with
``ros2msg`` schemas built from the installed ``.msg`` files, through the maintained
``mcap`` library; any rosbag2-aware reader (Foxglove, ``ros2 bag``, ``mcap_ros2``)
reads the files.
"""

from __future__ import annotations

import os
import sys
from collections import Counter
from pathlib import Path
from typing import BinaryIO

import numpy as np
from choirbot_interfaces.msg import TeamState
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy
from rclpy.serialization import deserialize_message

from choirbot.core.recording import Recording
from choirbot.errors import ChoirbotError
from choirbot.ros.figures import READY, hand_over
from choirbot.ros.introspection import matching_qos, message_class
from choirbot.ros.pose import TEAM_STATE_TOPIC, odometry_state, team_states

PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring",
}  # fmt: skip


def _msg_file(package: str, name: str) -> Path:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        path = Path(prefix) / "share" / package / "msg" / f"{name}.msg"
        if path.exists():
            return path
    raise ChoirbotError(f"no definition of {package}/msg/{name} under {prefixes}")


def _dependencies(package: str, text: str) -> list[str]:
    """The message types (``pkg/Name``) that the fields of a ``.msg`` text use."""
    found = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[-1] or "=" in line.split()[0]:
            continue
        field_type = line.split()[0].split("[")[0].split("<=")[0]
        if field_type in PRIMITIVES:
            continue
        if field_type == "Header":
            field_type = "std_msgs/Header"
        found.append(field_type if "/" in field_type else f"{package}/{field_type}")
    return found


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema of a type: its ``.msg`` text, then every type it uses, each
    after a line of 80 ``=`` and ``MSG: pkg/Name`` (rosbag2's layout)."""
    package, _, name = type_name.split("/")
    main = _msg_file(package, name).read_text()
    parts, seen, todo = [], {f"{package}/{name}"}, _dependencies(package, main)
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_package, dep_name = dep.split("/")
        text = _msg_file(dep_package, dep_name).read_text()
        parts.append(f"{'=' * 80}\nMSG: {dep}\n{text}")
        todo += _dependencies(dep_package, text)
    return "\n".join([main, *parts])


#: Printed once every wanted topic's publishers are matched (``matched``).
MATCHED_LINE = "recording: every topic's publishers matched"


class BagRecorder(Node):
    """Subscribes (raw, the publishers' QoS, keep-all) to topics and writes them to MCAP.

    :param topics: topics to record; empty: every topic, as it appears in the graph.
    :param use_sim_time: log times from ``/clock`` (sim time), as ``ros2 bag record
        --use-sim-time`` does, not the wall clock's.
    """

    def __init__(self, path: Path, topics: list[str], *, use_sim_time: bool = False, **node_kwargs) -> None:
        overrides = [Parameter("use_sim_time", value=True)] if use_sim_time else []
        super().__init__("bag_recorder", start_parameter_services=False, parameter_overrides=overrides, **node_kwargs)
        self.path = path
        self.wanted = set(topics)
        self.counts: Counter[str] = Counter()
        self._file: BinaryIO = open(path, "wb")
        self._writer = Writer(self._file, compression=CompressionType.NONE)  # CPU goes to keeping up
        self._writer.start(profile="ros2", library="choirbot")
        self._channels: dict[str, int] = {}
        self._subs: dict = {}
        #: Every wanted topic's subscription has matched every publisher the graph shows.
        self.matched = False
        # on the wall clock: with use_sim_time the node's clock stands still while the run is paused
        self.create_timer(0.1, self.subscribe_new_topics, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def subscribe_new_topics(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._channels or (self.wanted and topic not in self.wanted):
                continue
            if not self.count_publishers(topic):
                continue  # matching_qos needs the publishers' QoS
            schema = self._writer.register_schema(types[0], "ros2msg", message_definition(types[0]).encode())
            self._channels[topic] = self._writer.register_channel(topic, "cdr", schema, {"offered_qos_profiles": ""})
            qos = matching_qos(self, topic)
            qos.history = HistoryPolicy.KEEP_ALL
            cls = message_class(types[0])
            self._subs[topic] = self.create_subscription(
                cls, topic, lambda raw, topic=topic: self._write(topic, raw), qos, raw=True
            )
        if (
            not self.matched
            and self.wanted
            and all(
                t in self._subs and self._subs[t].get_publisher_count() >= self.count_publishers(t) > 0
                for t in self.wanted
            )
        ):
            self.matched = True
            print(MATCHED_LINE, flush=True)
            hand_over(READY, {"recorder": True})

    def _write(self, topic: str, raw: bytes) -> None:
        now = self.get_clock().now().nanoseconds
        self.counts[topic] += 1
        self._writer.add_message(self._channels[topic], log_time=now, data=raw, publish_time=now)

    def close(self) -> None:
        self._writer.finish()
        self._file.close()


def odometry_samples(
    path: Path, namespaces: list[str], rate_hz: float = 20.0, *, holonomic: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Every robot's state from a bag's ``/<ns>/odom``, sampled as the monitor does; or,
    in a bag with the team's states (``/team/state``: a large team's, whose robots do
    not all have their own odometry), from those.

    :return: ``times`` (T,) in s of the stamps, ``states`` (T, N, 7: the columns of
        :data:`~choirbot.core.recording.STATE_COLUMNS`).
    """
    index = {f"/{ns}/odom": i for i, ns in enumerate(namespaces)}
    recording = Recording(len(namespaces), round(1e9 / rate_hz))
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        whole = summary is not None and any(ch.topic == TEAM_STATE_TOPIC for ch in summary.channels.values())
        names, where = None, None  # a team state's names, and where each robot is in them (None: not all there)
        for _, channel, message in reader.iter_messages(topics=[TEAM_STATE_TOPIC] if whole else list(index),
                                                        log_time_order=True):  # fmt: skip
            if whole:
                msg = deserialize_message(message.data, TeamState)
                if msg.names != names:  # the same in every message but where the team changed
                    names, k = msg.names, {name: k for k, name in enumerate(msg.names)}
                    where = [k[ns] for ns in namespaces] if all(ns in k for ns in namespaces) else None
                if where is not None:
                    recording.add_team(*team_states(msg, where, holonomic))
            else:
                recording.add(index[channel.topic], *odometry_state(message.data, holonomic))
    if not recording.times:
        raise ChoirbotError(f"{path} holds no odometry of {namespaces[0]}..{namespaces[-1]}")
    return recording.arrays()


def bag_summary(path: Path) -> dict:
    """``ros2 bag info`` in a dict: duration, and per topic its type and message count."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None or summary.statistics is None:
        raise ChoirbotError(f"{path} has no summary: was the recording cut short?")
    stats = summary.statistics
    topics = {
        ch.topic: {"type": summary.schemas[ch.schema_id].name, "count": stats.channel_message_counts.get(cid, 0)}
        for cid, ch in summary.channels.items()
    }
    return {
        "messages": stats.message_count,
        "start_ns": stats.message_start_time,
        "duration_s": (stats.message_end_time - stats.message_start_time) * 1e-9,
        "topics": dict(sorted(topics.items())),
    }

"""Delivery of the toolbox's topics: history depth, and what a reader matched late gets.

A reliable writer only retransmits what is still in its history. With the last 1000
samples kept, a subscriber that falls up to 1000 messages behind (a recorder, or the
runner's monitor, on a loaded machine: about 3 s of a lockstep run at 100 Hz and a
real-time factor of 3) still receives every message; depth does not affect QoS
compatibility, so any ROS 2 subscriber matches as before.

A volatile writer owes a sample only to the readers it has matched when it writes it,
and DDS discovery is pairwise: one process seeing an endpoint says nothing of another.
So the team's own links are transient local (:data:`TEAM_QOS`): a reader that asks
for it (the team's nodes, a lockstep simulator) gets what was written before it was
matched, and no message of a lockstep run is lost to discovery.

A reader that missed a sample gets it again at the writer's next heartbeat: the
toolbox's Fast DDS profile (``fastdds.xml``) makes that 0.25 s instead of 3 s.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, MutableMapping
from pathlib import Path
from typing import Any
from weakref import WeakKeyDictionary

from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.subscription import Subscription

PUBLISHER_DEPTH = 1000

#: How soon (wall seconds) a reader of the team's links learns that a writer's process
#: has died: DDS liveliness, AUTOMATIC, so asserted by Fast DDS's own threads, which go
#: on while the process's Python is busy. A slow writer stays alive; a dead one is not
#: after its lease (measured: 0.99 s after a SIGKILL), one destroyed at once.
LIVELINESS_LEASE_SEC = 1.0

#: The team's own links (neighbour data; the commands between an agent's nodes, and
#: from its last node to the robot): reliable, the last 1000 kept, transient local, so
#: that a reader matched late still gets what it missed (no message, the first of a run
#: included, is lost to discovery), and a liveliness lease (above). Any ROS 2 reader
#: matches these writers: by default it asks for less (volatile, no lease).
TEAM_QOS = QoSProfile(
    depth=PUBLISHER_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_SEC),
)


class Liveliness:
    """Whether the writers that a node's team readers hear are alive, each reader by a
    key (a neighbour's id, a robot's name).

    A writer in another process is alive while DDS liveliness says so (its lease runs
    out once its process has died). Fast DDS asserts no liveliness to readers in the
    writer's own process (measured: a silent local writer looked dead after its lease),
    so a writer in this process is alive while it is matched: it goes only with its
    node. A reader that hears nobody hears nobody alive, whatever liveliness last said:
    a local writer destroyed (a fault in ``single``) may have been reported alive once
    and never reported lost, and its neighbours then waited for it 10 s, and the
    simulator 12 s (seen in the soak).
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._asserted: dict[Any, bool] = {}  # by key: the reader's last liveliness event
        self._readers: dict[Any, Subscription] = {}

    def subscribe(self, key: Any, create: Callable[[SubscriptionEventCallbacks], Subscription]) -> Subscription:
        """The reader of ``key``, made by ``create`` from the event callbacks it must be
        created with (a subscription's are given as it is made), and watched."""
        events = SubscriptionEventCallbacks(
            liveliness=lambda info: self._asserted.__setitem__(key, info.alive_count > 0), use_default_callbacks=False
        )
        self._readers[key] = reader = create(events)
        return reader

    def __contains__(self, key: Any) -> bool:
        """Whether ``key`` has its reader."""
        return key in self._readers

    def alive(self, key: Any) -> bool:
        """Whether a writer of ``key``'s reader is alive (queries the graph: call it when
        a wait has gone on, not at every message)."""
        reader = self._readers[key]
        if reader.get_publisher_count() == 0:
            return False
        if self._asserted.get(key):
            return True
        ours = {  # this participant's GUID prefix, from its reader's endpoint
            bytes(info.endpoint_gid[:12])
            for info in self._node.get_subscriptions_info_by_topic(reader.topic_name)
            if (info.node_name, info.node_namespace) == (self._node.get_name(), self._node.get_namespace())
        }
        return any(
            bytes(info.endpoint_gid[:12]) in ours for info in self._node.get_publishers_info_by_topic(reader.topic_name)
        )


#: The toolbox's data publishers take ROS 2's standard QoS-override parameters
#: (``qos_overrides.<topic>.publisher.durability`` ...). The runner uses them to make
#: the simulator's topics it records transient-local, as the team's links always are:
#: a recorder whose matching lags (discovery is pairwise, and under load was seen to
#: lag by seconds) still gets every message.
OVERRIDABLE = QoSOverridingOptions.with_default_policies()


#: Fast DDS's own variable for its XML profiles file (Fast DDS 2.x, as in Jazzy).
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
FASTDDS_PROFILE = Path(__file__).with_name("fastdds.xml")


def use_toolbox_dds_profile(env: MutableMapping[str, str]) -> None:
    """Point Fast DDS at the toolbox's profile in ``env``, unless the user named one.

    Measured on a recorded flagship beside two busy loops: with Fast DDS's 3 s
    heartbeat, the recorder's streams stalled for 2-5 s and 8 runs in 14 lost messages;
    with 0.1 s the longest stall was 0.4 s, and with 0.1, 0.25 or 0.5 s none of 13 runs
    lost any. ``scripts/bench_formation.py --heartbeats`` measures the speed it costs.
    Set it before ``rclpy.init``.
    """
    env.setdefault(PROFILES_VARIABLE, str(FASTDDS_PROFILE))


_TOPICS: WeakKeyDictionary[Publisher, str] = WeakKeyDictionary()


def publish_counted(publisher: Publisher, msg: Any, counts: Counter[str]) -> None:
    """Publish ``msg`` and count it in ``counts`` (what a node logs at shutdown, see
    :func:`choirbot.ros.spin.log_published`)."""
    topic = _TOPICS.get(publisher)
    if topic is None:  # rclpy asks the middleware each time: a publisher's topic never changes
        topic = _TOPICS[publisher] = publisher.topic_name
    publisher.publish(msg)
    counts[topic] += 1

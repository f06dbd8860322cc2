"""Delivery of the toolbox's topics: history depth, and matching before the first message.

QoS is otherwise the ROS default: reliable, volatile. A reliable writer only
retransmits what is still in its history. With the last 1000 samples kept, a
subscriber that falls up to 1000 messages behind (a recorder, or the orchestrator's
monitor, on a loaded machine: about 3 s of a lockstep run at 100 Hz and a real-time
factor of 3) still receives every message; depth does not affect QoS compatibility, so
any ROS 2 subscriber matches as before.

A volatile writer owes a sample only to the readers it has matched when it writes it,
and DDS discovery is pairwise: one process seeing an endpoint says nothing of another.
A lockstep run's first messages must not be lost, so its publishers wait (bounded) for
their readers before their first message.
"""

from __future__ import annotations

import time

from rclpy.publisher import Publisher

PUBLISHER_DEPTH = 1000


def wait_for_subscribers(publisher: Publisher, count: int, timeout_sec: float) -> bool:
    """Wait until ``publisher`` has matched ``count`` subscriptions (discovery runs in
    DDS's own threads: nothing needs spinning); return whether it did in time."""
    deadline = time.monotonic() + timeout_sec
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True

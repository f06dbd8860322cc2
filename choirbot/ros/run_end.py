"""How a run tells its agents it has ended, on any machine: one latched message.

The runner publishes ``/team/run_end`` (std_msgs/String, reliable, transient-local: a
late joiner gets it too) as it stops, its data a JSON object ``{"succeeded": bool,
"reason": str}``. Every agent host (``choirbot_agent``) listens and ends with exit
code 0 when the run succeeded, 1 otherwise; and if the runner's publisher goes away
without a word (the runner killed) for :data:`GONE_SEC`, with exit code 1 too. Gone is
its DDS liveliness lapsing (1 s after its process died, as the team's links:
:data:`choirbot.ros.qos.TEAM_QOS`), not discovery's participant lease: when the word of
a participant's end is lost, discovery keeps it for 20 s, and an agent started by hand
outlived its run by more than 30 s.

Only an agent started elsewhere has to tell a runner gone so: one the runner started
dies with it (the kernel's parent-death signal, :mod:`choirbot.runner.processes`) and
does not guess. A guess can be wrong: with 73 processes starting on two busy cores
(`grid24_tight` per node, in the soak), the runner's liveliness lapsed for over 5 s
while it was alive, and seven of its processes ended in the middle of its start-up.
"""

from __future__ import annotations

import ctypes
import json
import sys
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from choirbot.ros.qos import LIVELINESS_LEASE_SEC, Liveliness

RUN_END_TOPIC = "/team/run_end"
QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                 liveliness=LivelinessPolicy.AUTOMATIC,
                 liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_SEC))  # fmt: skip
#: Wall seconds without the runner's publisher, once seen, after which its run is over.
GONE_SEC = 5.0
#: Wall seconds an agent told the run's end waits, at most, for the runner to leave
#: first: a participant that hears another's writers go can deadlock in Fast DDS 2.14
#: (eProsima/Fast-DDS#6502), and the runner closes its own as soon as it has told.
RUNNER_LEAVES_SEC = 5.0


_PR_GET_PDEATHSIG = 2


def dies_with_its_parent() -> bool:
    """Whether the kernel ends this process when its parent dies (Linux's
    ``PR_SET_PDEATHSIG``, which the runner gives its children and exec keeps)."""
    if not sys.platform.startswith("linux"):
        return False
    signum = ctypes.c_int(0)
    ctypes.CDLL(None, use_errno=True).prctl(_PR_GET_PDEATHSIG, ctypes.byref(signum), 0, 0, 0)
    return signum.value != 0


def run_end_message(succeeded: bool, reason: str) -> String:
    return String(data=json.dumps({"succeeded": bool(succeeded), "reason": reason}))


class RunEndListener:
    """Hears the end of the run on ``node``'s graph: :attr:`ended` becomes (exit code,
    reason); with ``watch_runner``, also when the runner's publisher has been gone for
    :data:`GONE_SEC`."""

    def __init__(self, node: Node, watch_runner: bool = True) -> None:
        self.node = node
        self.ended: tuple[int, str] | None = None
        self.told = False  # the end came in the runner's own words (not the runner missed)
        self._seen_at: float | None = None  # when the runner's publisher was last seen alive
        self._liveliness = Liveliness(node)
        self._reader = self._liveliness.subscribe(RUN_END_TOPIC, lambda callbacks: node.create_subscription(
            String, RUN_END_TOPIC, self._on_end, QOS, event_callbacks=callbacks))  # fmt: skip
        if watch_runner:
            node.create_timer(1.0, self._check_runner)

    def _on_end(self, msg: String) -> None:
        try:
            end = json.loads(msg.data)
            code, reason = (0 if end["succeeded"] else 1), str(end["reason"])
        except (ValueError, KeyError, TypeError):
            self.node.get_logger().warning(f"{RUN_END_TOPIC}: not a run's end, ignored: {msg.data[:80]!r}")
            return
        self.ended, self.told = (code, reason), True
        self.node.get_logger().info(f"the run ended ({reason}): stopping")

    def runner_left(self) -> bool:
        """Whether the runner's publisher is gone from the graph (its participant closed)."""
        return self._reader.get_publisher_count() == 0

    def _check_runner(self) -> None:
        if self._liveliness.alive(RUN_END_TOPIC):
            self._seen_at = time.monotonic()
        elif self._seen_at is not None and time.monotonic() - self._seen_at > GONE_SEC and self.ended is None:
            self.ended = (1, f"the run's runner left without a word {GONE_SEC:g} s ago")
            self.node.get_logger().warning(f"{self.ended[1]}: stopping")

"""The runner's node on the team's graph: it watches the team (the simulator's team
state, or each robot's motion capture) and records it by its stamps (sim time), in a
ROS context of the runner's own (:class:`MonitorLink`)."""

from __future__ import annotations

import faulthandler
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from choirbot_interfaces.msg import TeamState
from geometry_msgs.msg import PoseStamped, Vector3
from rclpy.duration import Duration
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import String
from std_srvs.srv import Empty

from choirbot.core.frames import MOCAP_TOPIC
from choirbot.core.recording import SAMPLE_RATE_HZ, Recording
from choirbot.errors import ChoirbotError
from choirbot.ros.node import LeanNode
from choirbot.ros.pose import TEAM_STATE_QOS, TEAM_STATE_TOPIC, PoseDifferentiator, mocap_state, team_states
from choirbot.ros.qos import PUBLISHER_DEPTH
from choirbot.ros.run_end import QOS as RUN_END_QOS
from choirbot.ros.run_end import RUN_END_TOPIC, run_end_message
from choirbot.ros.signed import TWINS

#: Wall seconds after which the runner calls a service again that has not answered.
CALL_RETRY_SEC = 2.0
#: Wall seconds the runner waits, at most, for every agent to have heard that its run
#: ended (it goes on as soon as they have).
RUN_END_DELIVERY_SEC = 5.0
#: Wall seconds the runner may take to announce the run's end and close its own DDS
#: participant (see MonitorLink.close); then a stall that holds the GIL has so many more.
CLOSE_DEADLINE_SEC, STUCK_GRACE_SEC = 10.0, 5.0


class TeamMonitor(LeanNode):
    """Subscribes the simulator's ``/team/state`` (one message for the whole team, at
    the simulator's ``team_state_rate_hz``: taking every robot's odometry at every step
    cost this process most of a core), or with ``mocap`` each robot's motion capture (as
    vrpn_mocap publishes it: a rehearsal is judged by what the lab sees), and records
    the team at ``sample_rate_hz`` of sim time (see :class:`Recording`).

    With ``record_inputs`` (a topic: ``velocity`` or ``acceleration``) it also logs
    every guidance's input (``inputs_signed``: on its way to another of the agent's
    nodes, as the signed twin :mod:`choirbot.ros.signed` names). A lockstep guidance
    publishes one per step, the n-th for step n, so each is timed by its count times
    ``step_period_s``: timed by arrival, a monitor running behind would time them late.
    Guidance on timers (``step_period_s`` None) are timed by the latest pose stamp when
    their input arrives.
    """

    def __init__(
        self,
        namespaces: list[str],
        robots: list[str] | None = None,
        sample_rate_hz: float = SAMPLE_RATE_HZ,
        *,
        record_inputs: str | None = None,
        inputs_signed: bool = False,
        step_period_s: float | None = 0.01,
        holonomic: bool = False,
        mocap: bool = False,
        **node_kwargs,
    ) -> None:
        super().__init__("run_monitor", **node_kwargs)
        self.namespaces = namespaces
        self.robots = robots or namespaces  # each agent's robot, by its name on the team state or motion capture
        self.recording = Recording(len(namespaces), round(1e9 / sample_rate_hz))
        self.new_samples = 0
        #: Per agent, (sim time, |u|) of every input its guidance published (only with
        #: ``record_inputs``: it costs a message per agent per control tick).
        self.inputs: list[list[tuple[float, float]]] = [[] for _ in namespaces]
        self.records_inputs = record_inputs
        self.step_period_s = step_period_s
        self.holonomic = holonomic  # robots that move sideways: v is their speed (odometry_state)
        #: Per robot, the stamp (ns) of the latest state received.
        self.latest_stamp_ns: list[int] = [-1] * len(namespaces)
        self.mocap = mocap
        for i, (ns, robot) in enumerate(zip(namespaces, self.robots, strict=True)):
            if mocap:
                differ = PoseDifferentiator()
                self.create_subscription(
                    PoseStamped,
                    self.pose_topic(robot),
                    lambda msg, i=i, differ=differ: self._on_state(i, *mocap_state(differ, msg, holonomic)),
                    qos_profile_sensor_data,
                )
            if record_inputs:
                self.create_subscription(
                    TWINS[Vector3] if inputs_signed else Vector3,
                    f"/{ns}/{record_inputs}",
                    lambda msg, i=i: self._on_input(i, msg),
                    PUBLISHER_DEPTH,
                )

        if not mocap:
            self.create_subscription(TeamState, TEAM_STATE_TOPIC, self._on_team, TEAM_STATE_QOS)
        self._order: tuple[list[str], list[int]] = ([], [])  # the latest names, and where each robot is in them

    def pose_topic(self, robot: str) -> str:
        """Where this monitor reads ``robot``'s pose (a robot's name: ``agent_0``, ``cf0``)."""
        return MOCAP_TOPIC.format(name=robot) if self.mocap else TEAM_STATE_TOPIC

    def _on_team(self, msg: TeamState) -> None:
        if msg.names != self._order[0]:
            where = {name: k for k, name in enumerate(msg.names)}
            missing = [robot for robot in self.robots if robot not in where]
            if missing:
                self.get_logger().warning(
                    f"{TEAM_STATE_TOPIC} lists no {missing[:5]}{'...' if len(missing) > 5 else ''}: not recorded",
                    throttle_duration_sec=5.0,
                )
                return
            self._order = (msg.names, [where[robot] for robot in self.robots])
        stamp_ns, states = team_states(msg, self._order[1], self.holonomic)
        self.latest_stamp_ns = [stamp_ns] * len(self.namespaces)
        if self.recording.add_team(stamp_ns, states):
            self.new_samples += 1

    def _on_state(self, i: int, stamp_ns: int, state: tuple) -> None:
        self.latest_stamp_ns[i] = max(self.latest_stamp_ns[i], stamp_ns)
        if self.recording.add(i, stamp_ns, state):
            self.new_samples += 1

    def _on_input(self, i: int, msg: Any) -> None:
        if self.step_period_s is None:
            t = max(self.latest_stamp_ns) * 1e-9
        else:
            t = len(self.inputs[i]) * self.step_period_s
        self.inputs[i].append((t, float(np.linalg.norm([msg.x, msg.y, msg.z]))))


class RunError(ChoirbotError):
    """Raised when a run cannot go on: a child died, the graph never came up, sim time stalled."""


class Interrupted(ChoirbotError):
    """Raised at the next safe point after a stop was asked for (Ctrl-C, SIGTERM, the window closed)."""


class MonitorLink:
    """The runner's own place on the team's graph: an rclpy context of its own (rclpy's
    signal handlers left out: stopping is the runner's, see :mod:`choirbot.runner.api`),
    the :class:`TeamMonitor` on the lean executor, and the spinning every wait of the
    run goes through, which calls ``check()`` (a stop asked for, a process failed) at
    every turn.
    """

    def __init__(self, monitor_kwargs: dict, domain_id: int, check: Callable[[], None]) -> None:
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from choirbot.ros.executor import LeanExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.monitor = TeamMonitor(context=self.context, **monitor_kwargs)
            self.executor = LeanExecutor(context=self.context)
            self.executor.add_node(self.monitor)
            self._run_end = self.monitor.create_publisher(String, RUN_END_TOPIC, RUN_END_QOS)
        except BaseException:
            self.context.try_shutdown()
            raise
        self.check = check

    def spin_once(self) -> None:
        self.check()
        self.executor.spin_once(timeout_sec=0.05)

    def spin_until(self, done: Callable[[], bool], deadline: float, what: str, bound: str) -> None:
        """Spin until ``done()``; raise once the monotonic clock passes ``deadline``
        (``bound`` says what set it)."""
        while not done():
            self.check()
            if time.monotonic() > deadline:
                raise RunError(f"{bound}: still waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, service: str, deadline: float, bound: str, srv_type: Any = Empty) -> None:
        """Call ``service`` (std_srvs/Empty, or ``srv_type`` with its default request:
        calls that may be made twice) and wait for its answer. The call is made again
        every :data:`CALL_RETRY_SEC` without one: a server that has not matched this
        client's reader yet drops its answer ("failed to send response (timeout)"), and
        on a loaded machine a run waited out its whole start-up for an unpause that had
        been done at once."""
        client = self.monitor.create_client(srv_type, service)
        try:
            self.spin_until(client.service_is_ready, deadline, service, bound)
            futures = [client.call_async(srv_type.Request())]
            while not any(f.done() for f in futures):
                retry = time.monotonic() + CALL_RETRY_SEC
                answered_or_due = lambda at=retry: any(f.done() for f in futures) or time.monotonic() > at  # noqa: E731
                self.spin_until(answered_or_due, deadline, f"{service} to answer", bound)  # raises past the deadline
                if not any(f.done() for f in futures):
                    futures.append(client.call_async(srv_type.Request()))
        finally:
            self._destroy_client(client)

    def pause_physics(self) -> None:
        """Best effort, bounded, no checks: the simulator may already be gone."""
        client = self.monitor.create_client(Empty, "/pause_physics")
        future = client.call_async(Empty.Request()) if client.wait_for_service(timeout_sec=1.0) else None
        deadline = time.monotonic() + 2.0
        while future is not None and not future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        self._destroy_client(client)

    def _destroy_client(self, client: Any) -> None:
        """Destroyed now, not when the executor lets go of it."""
        self.monitor.destroy_client(client)
        self.executor.release()

    def close(self, end: tuple[bool, str] | None, stacks: Path, exit_when_stuck: bool) -> bool:
        """Close the runner's own DDS participant, while every process of the team is
        still up: first, with ``end`` (whether the run succeeded, and why), tell the
        agents started elsewhere that the run has ended (:mod:`choirbot.ros.run_end`;
        waiting up to :data:`RUN_END_DELIVERY_SEC` for them to have heard: they leave
        only after this participant has), then destroy the node and shut the context
        down, all within :data:`CLOSE_DEADLINE_SEC`.

        Fast DDS 2.14 deadlocks a participant that hears a remote writer go away (its
        receiving thread holds the discovery lock and waits for the event thread) just
        as its event thread wants that lock (eProsima/Fast-DDS#6502); rclpy holds the GIL
        in the destroy that waits then, and the runner's process hung for good (seen in
        the suite at a run's end, as the team went down and the runner's readers of
        discovery data unmatched their writers). Closed first, the runner's participant
        hears no team writer go. False if the close did not end by the deadline anyway
        (a participant that had deadlocked on a process dead in the middle of the run);
        every thread's stack then goes to ``stacks``.

        Only faulthandler's own thread runs while a call holds the GIL: it dumps the
        stacks :data:`STUCK_GRACE_SEC` after the deadline and, with ``exit_when_stuck``
        (the command line), ends the process with exit code 1. A stall that lets Python
        run is seen at the deadline: the teardown's thread is left where it is stuck,
        and the caller goes on."""
        done = threading.Event()

        def teardown() -> None:
            try:
                self.executor.shutdown(timeout_sec=0)
                if end is not None:
                    self._run_end.publish(run_end_message(*end))
                    self._run_end.wait_for_all_acked(Duration(seconds=RUN_END_DELIVERY_SEC))
                self.monitor.destroy_node()
                self.context.try_shutdown()
            finally:
                done.set()

        with open(stacks, "w") as out:
            faulthandler.dump_traceback_later(CLOSE_DEADLINE_SEC + STUCK_GRACE_SEC, exit=exit_when_stuck, file=out)
            try:
                threading.Thread(target=teardown, name="runner DDS teardown", daemon=True).start()
                closed = done.wait(CLOSE_DEADLINE_SEC)
            finally:
                faulthandler.cancel_dump_traceback_later()
            if not closed:
                faulthandler.dump_traceback(out)
        if closed:
            stacks.unlink()
        return closed

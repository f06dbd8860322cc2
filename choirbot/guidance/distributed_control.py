"""Guidance for distributed control laws: exchange states with neighbours, compute, publish.

A law is a subclass of :class:`DistributedControlGuidance` that overrides
:meth:`~DistributedControlGuidance.evaluate_velocity`; it may declare the parameters a
scenario gives it (:class:`~choirbot.core.parameters.LawParameter` class attributes)
and how its runs are judged (``convergence``, a
:class:`~choirbot.core.metrics.Convergence`). The runner needs nothing else of it.
"""

from __future__ import annotations

import inspect
from collections import Counter
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from geometry_msgs.msg import Vector3
from rclpy.clock import Clock, ClockType

from choirbot.communicator import MAX_ROUND_LEAD_SEC
from choirbot.core.metrics import Convergence
from choirbot.core.rounds import USABLE
from choirbot.core.scenario import DEFAULT_EDGE_PERIOD_S
from choirbot.errors import ParameterError, where_it_failed
from choirbot.guidance.control_rounds import (
    HELD_NEIGHBOURS,
    HELD_OUTPUT,
    HELD_POSE,
    HELD_RAISED,
    LAW_REASONS,
    EdgeDraws,
    HoldNotices,
    RoundClock,
    RoundOutcomes,
)
from choirbot.guidance.control_rounds import HELD_SOLVE as HELD_SOLVE  # the reasons are named from here too
from choirbot.guidance.control_rounds import LAW_FAILING_S as LAW_FAILING_S
from choirbot.guidance.figures import HELD_STEPS, REJECTED
from choirbot.guidance.guidance import Guidance
from choirbot.ros.cdr import vector3_bytes
from choirbot.ros.params import declare, declare_law_parameters, declare_positive
from choirbot.ros.pose import POSE_TIMEOUT_SEC
from choirbot.ros.signed import SIGNED_PARAMETER, CommandPublisher, declare_signed_output
from choirbot.ros.spin import log_counts, log_published

#: Braking gain (1/s) of an acceleration-commanded robot that holds.
HOLD_BRAKE_GAIN = 2.0


class DistributedControlGuidance(Guidance):
    """At ``update_frequency``: exchange positions (and velocities, with
    :attr:`shares_velocity`), ``evaluate_velocity``, ``send_input``.

    Subclasses implement :meth:`evaluate_velocity`. A round waits at most
    ``exchange_timeout_sec`` (ROS parameter, wall seconds; default 10 control periods;
    in lockstep, as long as the neighbour is alive). While any in-neighbour's data for
    the current round is missing the agent holds (:meth:`hold_input`: zero velocity, or
    braking for an acceleration input) rather than act on stale positions, says so
    once, and resumes by itself when the data return. On a time-varying graph (ROS
    parameter ``edge_probability`` below 1, with ``edge_seed``, drawn again every
    ``edge_period_sec`` of sim time) :meth:`evaluate_velocity` sees only the neighbours
    whose edge is up this round. ROS parameter ``is_leader`` (false): whether the
    scenario lists this agent among its ``leaders``; what a leader does is the law's to
    say. How rounds open, wait and close, without blocking the executor:
    :mod:`choirbot.guidance.control_rounds`.

    On a timer (the default, as on real robots) each tick opens the round of the node's
    clock (:meth:`control`); an agent whose pose source is quiet for
    ``pose_timeout_sec`` (wall seconds, ROS parameter) holds instead, and one whose
    process is told to stop commands the hold input once (:meth:`stop_robot`). With
    ``lockstep`` (see :class:`~choirbot.guidance.Guidance`) there is no timer: each
    odometry message starts the round its stamp falls on, so every agent computes round
    k from the positions of the simulator's step k (see :mod:`sim_bridge.simulator`; its
    clock rate must be ``update_frequency``).

    :param update_frequency: control rate (Hz), on the node's clock (sim time when
        ``use_sim_time`` is set); the default of the ROS parameter ``update_frequency``.
    :param input_topic: the default of the ROS parameter ``input_topic``: where the
        input is published (geometry_msgs/Vector3, or its signed twin with ROS parameter
        ``signed_output``: :mod:`choirbot.ros.signed`), ``velocity`` or ``acceleration``.
    :param law_defaults: defaults of the law's parameters that replace the class's.
    """

    #: How runs of this law are judged (None: they run for their duration).
    convergence: ClassVar[Convergence | None] = None
    #: What an agent tells its neighbours each round: its position (3,), or with this
    #: set its position and then its world-frame velocity (6,), as a law for double
    #: integrators needs.
    shares_velocity: ClassVar[bool] = False
    #: What the law's input is, ``velocity`` or ``acceleration``, when it is only one
    #: of them (None: it follows ``input_topic``); the runner refuses a robot that
    #: takes the other.
    computes: ClassVar[str | None] = None
    ros_parameters = ("input_topic", "edge_probability", "edge_seed", "edge_period_sec", "is_leader", "dims",
                      "update_frequency", "exchange_timeout_sec", "pose_timeout_sec", SIGNED_PARAMETER)  # fmt: skip

    def __init__(
        self,
        update_frequency: float,
        pos_handler: str | None = None,
        pos_topic: str | None = None,
        input_topic: str = "velocity",
        *,
        law_defaults: Mapping[str, Any] | None = None,
        **node_kwargs: Any,
    ) -> None:
        super().__init__(pos_handler, pos_topic, **node_kwargs)
        input_topic = declare(self, "input_topic", input_topic, "what the law computes: velocity or acceleration")
        if input_topic not in ("velocity", "acceleration"):
            raise _refused(self, "input_topic", "'velocity' or 'acceleration'", repr(input_topic))
        #: What the law computes: ``velocity`` or (a double integrator) ``acceleration``.
        self.input_topic: str = input_topic
        edges = self._edges = _declare_edges(self)
        self.edge_probability, self.edge_seed, self.edge_period_sec = edges.probability, edges.seed, edges.period_sec
        self.is_leader: bool = declare(self, "is_leader", False, "whether the scenario lists this agent as a leader")
        #: The dimensions the robot moves in: 2 (the plane) or 3 (it flies: its law's input is 3 numbers).
        self.dims: int = declare(self, "dims", 2, "the robot moves in the plane (2) or flies (3)")
        if self.dims not in (2, 3):
            raise _refused(self, "dims", "2 or 3", self.dims)
        self.update_frequency: float = declare_positive(self, "update_frequency", float(update_frequency),
                                                         "control rate (Hz)")  # fmt: skip
        self.communicator.timeout_sec = declare_positive(self, "exchange_timeout_sec", 10.0 / self.update_frequency,
                                                          "longest wait for neighbours (wall s)")  # fmt: skip
        self.communicator.expected_shape = (6,) if self.shares_velocity else (3,)
        self._round_clock = RoundClock(self.update_frequency)
        self.round_number = 0  # the round being computed (the shared clock's tick, the same at every agent)
        self._round_clock.bound(self.communicator, self.lockstep, MAX_ROUND_LEAD_SEC)
        #: The input, to the agent's controller (signed, by default) or to the robot itself.
        self.output = CommandPublisher(self, Vector3, input_topic, declare_signed_output(self, default=True))
        self.published: Counter[str] = Counter()
        #: Rounds the law gave a usable input for, and rounds held, by reason (HELD_*), and when.
        self._rounds = RoundOutcomes(self.get_namespace().strip("/"), self.update_frequency)
        self._notices = HoldNotices(self.get_logger())
        self.pose_timeout_sec: float = declare_positive(self, "pose_timeout_sec", POSE_TIMEOUT_SEC,
                                                         "older pose: hold (timers; wall s)")  # fmt: skip
        self.communicator.on_receive = lambda: self._collect(final=False)
        check_every = min(0.1, self.communicator.timeout_sec / 4)
        if self.exchange is not None:  # a group's agents share a timer
            self.exchange.every(self.agent_id, check_every, self._check_timeout)
        else:
            self.create_timer(check_every, self._check_timeout, clock=Clock(clock_type=ClockType.STEADY_TIME))
        if not self.lockstep:
            self.timer = self.create_timer(1.0 / self.update_frequency, self.control)
        declare_law_parameters(self, law_defaults)  # last: the node's own names are taken by now
        self.get_logger().info(f"Guidance {self.agent_id} started" + (" (lockstep)" if self.lockstep else ""))

    @property
    def holding(self) -> set[int]:
        """The in-neighbours whose data the agent holds for (empty: it does not)."""
        return self._notices.missing

    @property
    def _pose_lost(self) -> bool:  # what tests wait for
        return self._notices.pose_lost

    def control(self) -> None:
        """A timer tick: close the last round if it still waits (act on what is in, hold
        for the rest), then open the round of the node's clock, or hold when the pose
        source has gone quiet for ``pose_timeout_sec``. Every agent sends every tick, so
        no two agents wait for each other."""
        self._collect(final=True)
        if self._notices.pose(self.current_pose, self.pose_timeout_sec):
            self._hold(HELD_POSE)
            return
        self._open_round(self.get_clock().now().nanoseconds)

    def on_pose(self) -> None:
        """Lockstep: a new odometry message opens the round its stamp falls on."""
        if self.lockstep:
            self._open_round(self.current_pose.stamp_ns, stamp_ns=self.current_pose.stamp_ns)

    def _open_round(self, now_ns: int, stamp_ns: int | None = None) -> None:
        """Send the state of the round at ``now_ns`` (none without a pose, or when it is
        the current one already) to the out-neighbours; it closes from callbacks
        (:meth:`_collect`, :meth:`_check_timeout`): nothing here waits."""
        round_number = None if self.current_pose.position is None else self._round_clock.begin(now_ns)
        if round_number is None:
            return
        self.round_number = round_number
        state = self.shared_state()  # before the header, which it may change (an optimisation law's solve)
        self.communicator.neighbors_send(state, self.out_neighbors, True, round_number=round_number,
                                         stamp_ns=stamp_ns, header=self.round_header())  # fmt: skip
        self._round_clock.open()
        self._collect(final=False)

    def _collect(self, final: bool) -> None:
        """Act on the open round once its data are in (or ``final``: the wait ran out)."""
        data = self._round_clock.collect(self.communicator, self.in_neighbors, final)
        if data is not None:
            self._act(data)

    def _check_timeout(self) -> None:
        """Close the open round once its wait has run out (:meth:`RoundClock.wait_over
        <choirbot.guidance.control_rounds.RoundClock.wait_over>`)."""
        if self._round_clock.wait_over(self.communicator, self.in_neighbors, self.lockstep):
            self._collect(final=True)

    def stop_robot(self) -> None:
        """On timers, the process is going down: command the hold input (zero velocity)
        once. In lockstep the simulator stops a robot whose commands stop."""
        if not self.lockstep and self.current_pose.position is not None:
            self.send_input(self.hold_input())

    def shared_state(self) -> np.ndarray:
        """What this agent sends its neighbours: see :attr:`shares_velocity`."""
        if self.shares_velocity:
            return np.concatenate([self.current_pose.position, self.current_pose.world_velocity])
        return self.current_pose.position

    def round_header(self) -> tuple[int, ...]:
        """The header fields of this round's message, for a :attr:`wire` whose type has
        some (none for NeighborData); asked after :meth:`shared_state`."""
        return ()

    def _act(self, data: dict[int, np.ndarray]) -> None:
        """Command the law's input; hold while any neighbour's data are missing, or when
        the law gives no usable input (2 or 3 finite numbers) or raises."""
        missing = set(self.in_neighbors) - set(data)
        self._notices.neighbours(missing)
        if missing:
            self._hold(HELD_NEIGHBOURS)
            return
        data = self._edges.up(self.round_number, self.update_frequency, data)
        try:
            u = usable_input(self.evaluate_velocity(data), self.dims)
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: hold, and name it
            law_file = inspect.getsourcefile(type(self))
            self._hold(HELD_RAISED, f"raised {where_it_failed(exc, __file__, law_file)}")
            return
        if isinstance(u, str):
            self._hold(HELD_OUTPUT, u)
            return
        self._rounds.add(USABLE, self._round_t())
        self.send_input(u)

    def _round_t(self) -> float:
        """The sim time of the round's data, as the run's samples count it (its stamp:
        a round needs a pose)."""
        return self.current_pose.stamp_ns / 1e9

    def _hold(self, reason: str, what: str = "") -> None:
        """Command the hold input this round, for ``reason`` (a HELD_*); for the law's sake
        (:data:`LAW_REASONS`: ``what`` it gave or raised) say so, to the run too
        (:meth:`RoundOutcomes.law_held <choirbot.guidance.control_rounds.RoundOutcomes.law_held>`)."""
        if reason in LAW_REASONS:
            self._rounds.law_held(reason, what, self._round_t())
            self.get_logger().error(f"law {what}; holding", throttle_duration_sec=5.0)
        else:
            self._rounds.add(reason, self._round_t())
        self.send_input(self.hold_input())

    def evaluate_velocity(self, neigh_data: dict[int, np.ndarray]) -> np.ndarray:
        """The input u_i (3,) from ``{j: position_j}`` (with :attr:`shares_velocity`,
        ``{j: [position_j, velocity_j]}``, 6 numbers): a velocity in m/s, or for a double
        integrator (``input_topic`` acceleration) an acceleration in m/s^2, in the
        world frame. Implemented by subclasses; ``self.current_pose`` is this robot's."""
        raise NotImplementedError

    def hold_input(self) -> np.ndarray:
        """What the robot is commanded while it holds: zero velocity, or, for an
        acceleration input, a brake (``-HOLD_BRAKE_GAIN`` times its velocity)."""
        if self.input_topic == "acceleration" and self.current_pose.velocity is not None:
            return -HOLD_BRAKE_GAIN * self.current_pose.world_velocity
        return np.zeros(3)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        """Raise :class:`~choirbot.errors.ScenarioError` when a scenario does not fit the
        law (no leaders where it needs some, say); called with its parameters resolved,
        before anything starts. Anything fits, by default."""

    @classmethod
    def scenario_notes(cls, scenario: Any) -> tuple[list[str], dict]:
        """What the runner should say about a scenario of this law before it starts:
        lines to print, and entries for ``metrics.json`` (nothing, by default)."""
        return [], {}

    def report(self) -> None:
        if hasattr(self, "published"):
            log_published(self, self.published + self.communicator.published)
            log_counts(self, HELD_STEPS, {self.get_namespace().strip("/"): self._rounds.report()})
            rejected = self.communicator.rejection_counts()
            if rejected:
                log_counts(self, REJECTED, {self.get_namespace().strip("/"): rejected})

    def send_input(self, u: np.ndarray) -> None:
        """Publish ``u`` (3,), a usable input or the hold's."""
        self.output.publish(vector3_bytes(*u.tolist()), self.published)  # serialized (choirbot.ros.cdr)


def _declare_edges(node: DistributedControlGuidance) -> EdgeDraws:
    """The time-varying graph the node's rounds see: ROS parameters ``edge_probability``
    (1, the default: the graph as it is), ``edge_seed`` and ``edge_period_sec``."""
    probability = declare(node, "edge_probability", 1.0, "chance an edge is up in a round")
    if not 0 < probability <= 1:
        raise _refused(node, "edge_probability", "in (0, 1]", probability)
    seed = declare(node, "edge_seed", 0, "seed of the edges' draws (time-varying graph)")
    period = declare_positive(node, "edge_period_sec", DEFAULT_EDGE_PERIOD_S, "sim s between draws")
    return EdgeDraws(node.agent_id, node.in_neighbors, node.n_agents, probability, seed, period)


def _refused(node: DistributedControlGuidance, name: str, must_be: str, got: Any) -> ParameterError:
    """The error for a parameter's value that is not what it must be."""
    return ParameterError(f"{node.get_fully_qualified_name()}: parameter '{name}' must be {must_be}, got {got}")


def usable_input(u: Any, dims: int = 2) -> np.ndarray | str:
    """A law's result as the input to publish, (3,) (a planar law's (2,) with a zero
    z: for a robot in the plane, ``dims`` 2), or what was wrong with it, in words."""
    try:
        array = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        return f"returned {u!r}, not 2 or 3 finite numbers"
    if array.shape == (2,) and dims == 3:
        return f"returned {u!r}, 2 numbers for a robot that flies: its input is 3 (x, y, z)"
    if array.shape == (2,):
        array = np.append(array, 0.0)
    if array.shape != (3,) or not np.isfinite(array).all():
        return f"returned {u!r}, not 2 or 3 finite numbers"
    return array

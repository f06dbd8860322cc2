"""Guidance for distributed optimisation (ChoiRbot's ``OptimizationGuidance``): solve a
problem with the neighbours, one round of the algorithm per control step, then drive
to what it gives through the planner layer (:class:`~choirbot.core.planner.PointToPointPlanner`).

A law subclasses :class:`OptimizationGuidance` and writes one round of its algorithm
(:meth:`~OptimizationGuidance.begin_solve`, :meth:`~OptimizationGuidance.message`,
:meth:`~OptimizationGuidance.update`, :meth:`~OptimizationGuidance.finish`); the base
runs the rounds over the neighbour exchange (choirbot_interfaces/OptimizationData on
``/agent_i/optimization``), keeps them bounded, and drives the robot to its goal.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from choirbot.communicator import OPTIMIZATION_WIRE
from choirbot.core.alive_wait import ALIVE_WAIT_SEC
from choirbot.core.graphs import unreached
from choirbot.core.parameters import LawParameter
from choirbot.core.planner import PointToPointPlanner
from choirbot.core.rounds import USABLE
from choirbot.errors import ParameterError, ScenarioError, where_it_failed
from choirbot.guidance.calls import PendingCalls
from choirbot.guidance.distributed_control import (
    HELD_NEIGHBOURS,
    HELD_OUTPUT,
    HELD_RAISED,
    HELD_SOLVE,
    DistributedControlGuidance,
    usable_input,
)
from choirbot.guidance.figures import LAW_ERRORS, LAW_FIGURES, SOLVES
from choirbot.ros.figures import hand_over
from choirbot.ros.params import declare


class OptimizationGuidance(DistributedControlGuidance):
    """Rounds of a distributed algorithm, one per control step, and a robot driven to
    its :attr:`goal` (none: it holds).

    Solves are numbered; every agent begins solve ``s`` at the same round, its
    ``start``. The first (``solves_at_start``) begins at round 0, the run's first step;
    a law starts another with :meth:`request_solve`, at a start no sooner than
    :meth:`next_start`: ``graph_diameter`` rounds after the next, by when every agent
    has heard of it (each message carries the newest solve its sender knows, and its
    start). A newer solve replaces one still running.

    In a round of a solve each agent sends :meth:`message` to its out-neighbours, and
    :meth:`update` takes its in-neighbours' (in the order of ``in_neigh``), until it
    says the agent is done (it keeps sending its last message: the others may still
    need it); :meth:`finish` then sets :attr:`goal`. An agent that hears of a newer
    solve leaves the one it is in (its problem has changed: the newer one will say),
    and keeps its goal meanwhile. A solve
    fails, the robot holds until another begins, and the run's report says why, when a
    neighbour's round of it is missing (its data did not come within
    ``exchange_timeout_sec``, or it is not in the solve: its own failed), when it takes
    more than ``max_rounds``, or when the law's code raises (said on the run's console
    at once, and the run is no success, as for a control law that raises).

    A round waits (boundedly) for the answers of the service calls the law makes with
    :meth:`call`. ROS parameter ``graph_diameter`` (default N - 1, the most it can be):
    the runner gives the scenario's graph's.
    """

    wire = OPTIMIZATION_WIRE
    computes = "velocity"
    #: Whether solve 1 begins at round 0 (else solves begin only on :meth:`request_solve`).
    solves_at_start: ClassVar[bool] = True
    ros_parameters = ("graph_diameter",)

    max_rounds = LawParameter(200, "most rounds a solve may take", positive=True)
    gain = LawParameter(1.0, "planner: position gain (1/s)", positive=True)
    max_speed = LawParameter(kind="float", positive=True, derive=lambda sc: sc.model.max_speed,
                             description="planner: top speed (m/s; by default, the robot model's)")  # fmt: skip
    arrival_m = LawParameter(0.1, "planner: a robot this close to its goal has arrived (m)", positive=True)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        name = f"{self.get_fully_qualified_name()}: {type(self).__name__} is an optimisation law"
        if not self.lockstep:
            raise ParameterError(f"{name}: it runs in lockstep only for now (parameter 'lockstep' true)")
        if self.edge_probability < 1:
            raise ParameterError(f"{name}: it solves on the graph as it is (parameter 'edge_probability' 1)")
        self.graph_diameter: int = declare(self, "graph_diameter", self.n_agents - 1, "the graph's diameter")
        #: The planner layer (None for a law that takes its parameters away: it computes its input itself).
        self.planner = None if self.gain is None else PointToPointPlanner(self.gain, self.max_speed, self.arrival_m)
        self.communicator.expected_shape = tuple(self.message_shape())
        self.communicator.payload_problem = self.message_problem
        #: The newest solve this agent knows of, and the round it begins at.
        self.solve, self.solve_start = (1, 0) if self.solves_at_start else (0, None)
        self.solving = False
        self.solve_round = 0  # rounds of the running (or last) solve done
        #: The solve begun last, the one the rounds are for (:attr:`solve` may be newer), and its start.
        self.begun, self.begun_at = 0, 0
        self._message = np.zeros(self.communicator.expected_shape)
        self._message_of = 0  # the solve the message is a round of (0: none)
        #: Where the robot is to go (x, y), or None: it holds.
        self.goal: np.ndarray | None = None
        self._arrived = False
        self._calls = PendingCalls(self._answer, self._settled, self._given_up)
        self._deferred: tuple[int, int | None] | None = None  # the round waiting for the calls
        self._errors = 0  # law errors so far
        #: Why the robot holds till the next solve (a HELD_* reason, and what happened), or None.
        self._failed: tuple[str, str] | None = None

    # -- what a law writes -------------------------------------------------------------

    def message_shape(self) -> tuple[int, ...]:
        """The shape of every round's message (a neighbour's of another shape is dropped)."""
        raise NotImplementedError

    def message_problem(self, message: np.ndarray) -> str:
        """What is wrong with a neighbour's message, in words ("" when nothing: the
        default); such a message is dropped and counted, as NaN is."""
        return ""

    def begin_solve(self) -> None:
        """Solve :attr:`begun` begins: set up from ``self.current_pose``."""
        raise NotImplementedError

    def message(self) -> np.ndarray:
        """What this agent sends this round."""
        raise NotImplementedError

    def update(self, received: list[np.ndarray]) -> bool:
        """One round on the in-neighbours' messages; whether this agent is done (a true
        value: done; false or None: not yet)."""
        raise NotImplementedError

    def finish(self) -> None:
        """The solve is done: set :attr:`goal` from its result."""
        raise NotImplementedError

    def arrive(self) -> None:
        """The robot has arrived at :attr:`goal` (once per goal; it holds there). Nothing, by default."""

    def solve_record(self) -> dict:
        """What the run's report lists of this agent's part in a finished solve."""
        return {}

    def law_figures(self) -> dict:
        """What the run's report lists of this agent's work as its node stops (an MPC's
        QP times), JSON-able; nothing, by default."""
        return {}

    def solve_announced(self, solve: int) -> None:
        """This agent has heard of a newer solve (before it begins). Nothing, by default."""

    def next_start(self) -> int:
        """The soonest round a solve asked for now can begin at, at every agent."""
        return self.round_number + 1 + self.graph_diameter

    def request_solve(self, solve: int, start: int | None = None) -> None:
        """Begin solve ``solve`` (newer than :attr:`solve`) at round ``start`` (default
        and at the soonest: :meth:`next_start`), at every agent."""
        self._hear(solve, max(start or 0, self.next_start()))

    def call(self, what: str, client: Any, request: Any, on_reply: Callable[[Any], None],
             repeatable: bool = False) -> None:  # fmt: skip
        """Call a service (once it is there); the next round waits for the answer, so that
        every agent's rounds see the same answers. The wait is at most half the
        exchange's (``exchange_timeout_sec``, before the first round half of
        :data:`~choirbot.core.alive_wait.ALIVE_WAIT_SEC`): the neighbours wait for
        that round too. An answer that comes later is still taken. What ``on_reply``
        raises is named in the log and the report, and the robot holds. A
        ``repeatable`` call (a question the server may answer twice) is made again while
        its answer has not come: a loaded server can drop one
        (:mod:`choirbot.guidance.calls`)."""
        self._calls.call(what, client, request, on_reply, repeatable)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        if scenario.edge_probability < 1:
            raise ScenarioError(f"{scenario.guidance.cls} solves on the graph as it is: a time-varying graph "
                                "(graph.time_varying) would drop rounds of its solves")  # fmt: skip
        a = scenario.adjacency
        deaf, unheard = unreached(a, [0]), unreached(a.T, [0])  # strongly connected: 0 reaches all, all reach 0
        if deaf or unheard:
            who = f"agents {deaf} never hear from agent 0" if deaf else f"agent 0 never hears from agents {unheard}"
            raise ScenarioError(f"the graph is not connected: {who}, and the team solves together")

    # -- the rounds --------------------------------------------------------------------

    def _open_round(self, now_ns: int, stamp_ns: int | None = None) -> None:
        if self._calls.waiting:  # the round waits for the answers it needs
            self._deferred = (now_ns, stamp_ns)
            return
        super()._open_round(now_ns, stamp_ns)

    def shared_state(self) -> np.ndarray:
        if self.solve_start is not None and self.round_number >= self.solve_start and self.begun != self.solve:
            self._begin()
        return self._message

    def round_header(self) -> tuple[int, ...]:
        return (self._message_of, self.solve, self.solve_start or 0)

    def _begin(self) -> None:
        self.begun, self.begun_at, self.solving, self.solve_round = self.solve, self.solve_start, True, 0
        self._message_of = 0  # until this solve's first message is made
        self._failed = None
        self._begun_wall = time.monotonic()
        if self._solve_code("begin_solve", self.begin_solve)[0]:
            self._solve_code("message", lambda: self._set_message(self.message()))

    def _set_message(self, message: np.ndarray) -> None:
        message = np.asarray(message, dtype=float)
        if message.shape != self.communicator.expected_shape:
            raise ValueError(f"message() gave shape {message.shape}, not {self.communicator.expected_shape}")
        self._message, self._message_of = message, self.begun

    def _act(self, data: dict[int, np.ndarray]) -> None:
        missing = set(self.in_neighbors) - set(data)
        if missing != self.holding:
            self._report_holding(missing)
        for j in self.in_neighbors:
            if j in data:
                self._hear(*self.communicator.header(j)[1:])
        if self.solving and self.solve != self.begun:  # its problem has changed: the newer solve will say
            self.solving = False
            self.get_logger().info(f"solve {self.begun} left at its round {self.solve_round}: solve {self.solve} "
                                   "is coming")  # fmt: skip
        if missing:
            if self.solving:
                self._fail(f"no data from agent(s) {sorted(missing)} within {self.communicator.timeout_sec:g} s")
            self._rounds.add(HELD_NEIGHBOURS, self._round_t())
            self.send_input(self.hold_input())
            return
        if self.solving:
            outside = [j for j in self.in_neighbors if self.communicator.header(j)[0] != self.begun]
            if outside:
                self._fail(f"agent(s) {outside} sent no round of solve {self.begun} (theirs failed or never began)")
            else:
                self._round([data[j] for j in self.in_neighbors])
        if self._failed is not None:  # till the next solve
            reason, why = self._failed
            if reason == HELD_SOLVE:
                self._rounds.add(HELD_SOLVE, self._round_t())
                self.send_input(self.hold_input())
            else:
                self._hold_for_the_law(reason, why)
            return
        try:
            u = usable_input(self.command(), self.dims)
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: hold, and name it
            self._hold_for_the_law(HELD_RAISED, f"command() raised {self._where(exc)}")
            return
        if isinstance(u, str):
            self._hold_for_the_law(HELD_OUTPUT, f"command() {u}")
            return
        self._rounds.add(USABLE, self._round_t())
        self.send_input(u)

    def _round(self, received: list[np.ndarray]) -> None:
        ok, done = self._solve_code("update", lambda: self.update(received))
        if not ok:
            return
        self.solve_round += 1
        if not self._solve_code("message", lambda: self._set_message(self.message()))[0]:
            return
        if done:
            self.solving = False
            self.goal, self._arrived = None, False
            if self._solve_code("finish", self.finish)[0]:
                wall = round(time.monotonic() - self._begun_wall, 4)  # the benchmark's: it differs run to run
                record = {**self._record(), "start_round": self.begun_at, "wall_s": wall, **self.solve_record()}
                hand_over(SOLVES, {f"{self._name} solve {self.begun}": record})
                self.get_logger().info(f"solve {self.begun} done in {self.solve_round} rounds")
        elif self.solve_round >= self.max_rounds:
            self._fail(f"not done within max_rounds = {self.max_rounds}")

    def _record(self) -> dict:
        """What every record of this agent's part in the solve begun holds."""
        return {"solve": self.begun, "rounds": self.solve_round, "t": self.begun_at / self.update_frequency}

    def _solve_code(self, what: str, function: Callable[[], Any]) -> tuple[bool, Any]:
        """Call the law's code for the running solve: whether it returned, and what; a
        raise fails the solve."""
        try:
            return True, function()
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
            self._fail(f"{what}() raised {self._where(exc)}", HELD_RAISED)
            return False, None

    def _fail(self, why: str, reason: str = HELD_SOLVE) -> None:
        """End the running solve: the robot holds until another one begins (counted as
        ``reason``), and its neighbours' rounds of the solve fail too (its messages are of none)."""
        self.solving, self.goal, self._message_of = False, None, 0
        self._failed = (reason, why)
        self.get_logger().error(f"solve {self.begun} failed at its round {self.solve_round}: {why}; holding")
        hand_over(SOLVES, {f"{self._name} solve {self.begun}": {**self._record(), "failed": why}})

    def _law_raised(self, what: str, exc: Exception) -> None:
        """The law's code outside a solve's rounds raised: the robot holds till the next solve."""
        self.goal, self._failed = None, (HELD_RAISED, f"{what} raised {self._where(exc)}")

    def _report_error(self, what: str, why: str) -> None:
        self._errors += 1
        self.get_logger().error(f"{what}: {why}")
        t = self.round_number / self.update_frequency
        hand_over(LAW_ERRORS, {f"{self._name} error {self._errors}": f"t = {t:g} s: {what}: {why}"})

    def _where(self, exc: Exception) -> str:
        return where_it_failed(exc, __file__, inspect.getsourcefile(type(self)))

    def _hear(self, solve: int, start: int) -> None:
        if solve > self.solve:
            self.solve, self.solve_start = solve, start
            self.solve_announced(solve)

    def command(self) -> np.ndarray:
        """The robot's input this round (3,), while its neighbours' data are in: by
        default towards :attr:`goal` (the planner's velocity), stopped there or without
        one. A law that computes its input itself (an MPC) returns it instead."""
        position = self.current_pose.position
        if self.goal is None:
            return np.zeros(3)
        if self.planner.arrived(position, self.goal):
            if not self._arrived:
                self._arrived = True
                try:
                    self.arrive()
                except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
                    self._law_raised("arrive()", exc)
            return np.zeros(3)
        return np.append(self.planner.velocity(position, self.goal), 0.0)

    def report(self) -> None:
        super().report()
        figures = self.law_figures() if hasattr(self, "_calls") else {}  # a node whose start failed has none
        if figures:
            hand_over(LAW_FIGURES, {self._name: figures})

    @property
    def _name(self) -> str:
        return self.get_namespace().strip("/")

    # -- service calls that rounds wait for --------------------------------------------

    def _answer(self, what: str, on_reply: Callable[[Any], None], future: Any) -> None:
        try:
            on_reply(future.result())
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
            self._law_raised(f"the answer to {what}", exc)

    def _settled(self) -> None:
        if self._deferred is not None:
            deferred, self._deferred = self._deferred, None
            self._open_round(*deferred)

    def _given_up(self, what: str, waited: float) -> None:
        """The robot keeps its goal: the answer may yet come."""
        self._report_error(what, f"no answer within {waited:.2f} s; the rounds go on without it")

    def _check_timeout(self) -> None:
        wait = self.communicator.timeout_sec if self._last_round is not None else ALIVE_WAIT_SEC
        self._calls.poll(wait / 2)
        super()._check_timeout()

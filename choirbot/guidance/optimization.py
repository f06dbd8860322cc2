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
from choirbot.core.parameters import LawParameter
from choirbot.core.planner import PointToPointPlanner
from choirbot.errors import where_it_failed
from choirbot.guidance.distributed_control import HELD_NEIGHBOURS, DistributedControlGuidance
from choirbot.ros.figures import SOLVES, hand_over
from choirbot.ros.params import declare

#: Wall seconds a service call the next round needs (the task table's answer) may take
#: before the agent gives up on it and goes on without.
CALL_TIMEOUT_SEC = 5.0


class OptimizationGuidance(DistributedControlGuidance):
    """Rounds of a distributed algorithm, one per control step, and a robot driven to
    its :attr:`goal` (none: it holds).

    Solves are numbered; every agent begins solve ``s`` at the same round, its
    ``start``. The first (``solves_at_start``) begins at round 0, the run's first step;
    a law starts another with :meth:`request_solve`: it begins ``graph_diameter`` rounds
    after the next, by when every agent has heard of it (each message carries the newest
    solve its sender knows, and its start). A newer solve replaces one still running.

    In a round of a solve each agent sends :meth:`message` to its out-neighbours, and
    :meth:`update` takes its in-neighbours' (in the order of ``in_neigh``), until it
    says the agent is done (it keeps sending its last message: the others may still
    need it); :meth:`finish` then sets :attr:`goal`, unless the agent has heard of a
    newer solve meanwhile (its problem has changed: the newer one will say). A solve fails, the robot holds and
    the run's report says why, when a neighbour's data miss a round (their wait,
    ``exchange_timeout_sec``, ran out), when it takes more than ``max_rounds``, or
    when the law's code raises.

    ROS parameter ``graph_diameter`` (default N - 1, the most it can be): the runner
    gives the scenario's graph's.
    """

    wire = OPTIMIZATION_WIRE
    computes = "velocity"
    #: Whether solve 1 begins at round 0 (else solves begin only on :meth:`request_solve`).
    solves_at_start: ClassVar[bool] = True

    max_rounds = LawParameter(200, "most rounds a solve may take", positive=True)
    gain = LawParameter(1.0, "planner: position gain (1/s)", positive=True)
    max_speed = LawParameter(0.22, "planner: top speed (m/s)", positive=True)
    arrival_m = LawParameter(0.1, "planner: a robot this close to its goal has arrived (m)", positive=True)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.graph_diameter: int = declare(self, "graph_diameter", self.n_agents - 1, "the graph's diameter")
        self.planner = PointToPointPlanner(self.gain, self.max_speed, self.arrival_m)
        self.communicator.expected_shape = tuple(self.message_shape())
        self.communicator.payload_problem = self.message_problem
        #: The newest solve this agent knows of, and the round it begins at.
        self.solve, self.solve_start = (1, 0) if self.solves_at_start else (0, None)
        self.solving = False
        self.solve_round = 0  # rounds of the running (or last) solve done
        #: The solve begun last: the one the rounds are for (:attr:`solve` may be newer).
        self.begun, self.begun_at = 0, 0
        self._message = np.zeros(self.communicator.expected_shape)
        #: Where the robot is to go (x, y), or None: it holds.
        self.goal: np.ndarray | None = None
        self._arrived = False
        self.failures = 0
        self._calls: dict[str, list] = {}  # what -> [client, request, on_reply, sent]
        self._deferred: tuple[int, int | None] | None = None  # the round waiting for them
        self._deferred_since = 0.0  # since when (monotonic)

    # -- what a law writes -------------------------------------------------------------

    def message_shape(self) -> tuple[int, ...]:
        """The shape of every round's message (a neighbour's of another shape is dropped)."""
        raise NotImplementedError

    def message_problem(self, message: np.ndarray) -> str:
        """What is wrong with a neighbour's message, in words ("" when nothing: the
        default); such a message is dropped and counted, as NaN is."""
        return ""

    def begin_solve(self) -> None:
        """Solve :attr:`solve` begins: set up from ``self.current_pose``."""
        raise NotImplementedError

    def message(self) -> np.ndarray:
        """What this agent sends this round."""
        raise NotImplementedError

    def update(self, received: list[np.ndarray]) -> bool:
        """One round on the in-neighbours' messages; whether this agent is done."""
        raise NotImplementedError

    def finish(self) -> None:
        """The solve is done: set :attr:`goal` from its result."""
        raise NotImplementedError

    def arrive(self) -> None:
        """The robot has arrived at :attr:`goal` (once per goal; it holds there). Nothing, by default."""

    def solve_record(self) -> dict:
        """What the run's report lists of this agent's part in a finished solve."""
        return {}

    def request_solve(self, solve: int) -> None:
        """Begin solve ``solve`` (newer than :attr:`solve`), at every agent, as soon as
        all have heard of it."""
        self._hear(solve, self.round_number + 1 + self.graph_diameter)

    def solve_announced(self, solve: int) -> None:
        """This agent has heard of a newer solve (before it begins). Nothing, by default."""

    def call(self, what: str, client: Any, request: Any, on_reply: Callable[[Any], None]) -> None:
        """Call a service (once it is there); the next round waits for its reply (at
        most :data:`CALL_TIMEOUT_SEC`), so that every agent's rounds see the same answers."""
        self._calls[what] = [client, request, on_reply, False]
        self._send_calls()

    # -- the rounds --------------------------------------------------------------------

    def _open_round(self, now_ns: int, stamp_ns: int | None = None) -> None:
        if self._calls:  # the round waits for the answers it needs
            if self._deferred is None:
                self._deferred_since = time.monotonic()
            self._deferred = (now_ns, stamp_ns)
            return
        super()._open_round(now_ns, stamp_ns)

    def shared_state(self) -> np.ndarray:
        if self.solve_start is not None and self.round_number >= self.solve_start and self.begun != self.solve:
            self._begin()
        return self._message

    def round_header(self) -> tuple[int, ...]:
        return (self.solve, self.solve_start or 0)

    def _begin(self) -> None:
        self.begun, self.begun_at, self.solving, self.solve_round = self.solve, self.solve_start, True, 0
        self._begun_wall = time.monotonic()
        if self._law("begin_solve", self.begin_solve):
            self._law("message", lambda: self._set_message(self.message()))

    def _set_message(self, message: np.ndarray) -> None:
        message = np.asarray(message, dtype=float)
        if message.shape != self.communicator.expected_shape:
            raise ValueError(f"message() gave shape {message.shape}, not {self.communicator.expected_shape}")
        self._message = message

    def _act(self, data: dict[int, np.ndarray]) -> None:
        missing = set(self.in_neighbors) - set(data)
        if missing != self.holding:
            self._report_holding(missing)
        for j in self.in_neighbors:
            if j in data:
                self._hear(*self.communicator.header(j))
        if missing:
            if self.solving:
                wait = self.communicator.timeout_sec
                self._fail(f"no data from agent(s) {sorted(missing)} within {wait:g} s")
            self.held[HELD_NEIGHBOURS] += 1
            self.send_input(self.hold_input())
            return
        if self.solving:
            self._round([data[j] for j in self.in_neighbors])
        self.usable += 1
        self.send_input(self._drive())

    def _round(self, received: list[np.ndarray]) -> None:
        done = self._law("update", lambda: self.update(received))
        if not self.solving:
            return
        self.solve_round += 1
        if not self._law("message", lambda: self._set_message(self.message())):
            return
        if done:
            self.solving = False
            if self.solve != self.begun:  # its problem has changed meanwhile: the newer solve will say
                self.get_logger().info(f"solve {self.begun} done, but solve {self.solve} is coming: not acted on")
                return
            self.goal, self._arrived = None, False
            if self._law("finish", self.finish):
                wall = round(time.monotonic() - self._begun_wall, 4)  # the benchmark's: it differs run to run
                record = {"solve": self.begun, "start_round": self.begun_at, "rounds": self.solve_round, "wall_s": wall}
                hand_over(SOLVES, {f"{self._name} solve {self.begun}": {**record, **self.solve_record()}})
                self.get_logger().info(f"solve {self.begun} done in {self.solve_round} rounds")
        elif self.solve_round >= self.max_rounds:
            self._fail(f"not done within max_rounds = {self.max_rounds}")

    def _law(self, what: str, function: Callable[[], Any]) -> Any:
        """Call the law's code; a raise fails the solve (and gives False)."""
        try:
            result = function()
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
            self._fail(f"{what} raised {where_it_failed(exc, __file__, inspect.getsourcefile(type(self)))}")
            return False
        return True if result is None else result

    def _fail(self, why: str) -> None:
        """End the running solve: the robot holds until another one succeeds."""
        self.solving, self.goal, self.failures = False, None, self.failures + 1
        self.get_logger().error(f"solve {self.begun} failed at its round {self.solve_round}: {why}; holding")
        hand_over(SOLVES, {f"{self._name} solve {self.begun}": {"solve": self.begun, "failed": why,
                                                                 "rounds": self.solve_round}})  # fmt: skip

    def _hear(self, solve: int, start: int) -> None:
        if solve > self.solve:
            self.solve, self.solve_start = solve, start
            self.solve_announced(solve)

    def _drive(self) -> np.ndarray:
        """Towards the goal (the planner's velocity); stopped there, or without one."""
        position = self.current_pose.position
        if self.goal is None:
            return np.zeros(3)
        if self.planner.arrived(position, self.goal):
            if not self._arrived:
                self._arrived = True
                self._law("arrive", self.arrive)
            return np.zeros(3)
        return np.append(self.planner.velocity(position, self.goal), 0.0)

    @property
    def _name(self) -> str:
        return self.get_namespace().strip("/")

    # -- service calls that rounds wait for --------------------------------------------

    def _send_calls(self) -> None:
        waited = time.monotonic() - self._deferred_since if self._deferred is not None else 0.0
        for what, call in list(self._calls.items()):
            client, request, on_reply, sent = call
            if not sent and client.service_is_ready():
                call[3] = True
                future = client.call_async(request)
                future.add_done_callback(lambda f, what=what, on_reply=on_reply: self._replied(what, f, on_reply))
            elif waited > CALL_TIMEOUT_SEC:
                self.get_logger().error(f"{what}: no answer within {CALL_TIMEOUT_SEC:g} s; going on without it")
                self._replied(what, None, None)

    def _replied(self, what: str, future: Any, on_reply: Callable[[Any], None] | None) -> None:
        if self._calls.pop(what, None) is None:
            return  # given up on already
        if on_reply is not None:
            self._law(f"the answer to {what}", lambda: on_reply(future.result()))
        if not self._calls and self._deferred is not None:
            deferred, self._deferred = self._deferred, None
            super()._open_round(*deferred)

    def _check_timeout(self) -> None:
        self._send_calls()
        super()._check_timeout()

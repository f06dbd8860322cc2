"""Guidance for distributed optimisation (ChoiRbot's ``OptimizationGuidance``): solve a
problem with the neighbours, one round of the algorithm per control step, then drive
to what it gives through the planner layer (:class:`~choirbot.core.planner.PointToPointPlanner`).

A law subclasses :class:`OptimizationGuidance` and writes one round of its algorithm;
the base runs the rounds over the neighbour exchange (choirbot_interfaces/OptimizationData
on ``/agent_i/optimization``), keeps them bounded, and drives the robot to its goal. In
a round of a solve each agent sends :meth:`~OptimizationGuidance.message` to its
out-neighbours, and :meth:`~OptimizationGuidance.update` takes its in-neighbours' (in
the order of ``in_neigh``), until it says the agent is done (it keeps sending its last
message: the others may still need it); :meth:`~OptimizationGuidance.finish` then sets
the goal. Solves are numbered, and begin at the same round at every agent (each with
:meth:`~OptimizationGuidance.begin_solve`): the first at round 0, another when a law
asks for it. One fails, and the robot holds till the next, when a neighbour's round of
it is missing, when it takes more than ``max_rounds``, or when the law's code raises
(said on the run's console at once, and the run is no success, as for a control law
that raises): how, in :class:`~choirbot.guidance.solves.Solves`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from choirbot.communicator import OPTIMIZATION_WIRE
from choirbot.core.alive_wait import ALIVE_WAIT_SEC
from choirbot.core.parameters import LawParameter
from choirbot.core.planner import PointToPointPlanner
from choirbot.core.rounds import USABLE
from choirbot.errors import ParameterError, where_it_failed
from choirbot.guidance.calls import PendingCalls
from choirbot.guidance.control_rounds import HELD_NEIGHBOURS, HELD_OUTPUT, HELD_RAISED, HELD_SOLVE
from choirbot.guidance.distributed_control import DistributedControlGuidance, usable_input
from choirbot.guidance.figures import LAW_FIGURES
from choirbot.guidance.solves import Solves, check_solvable
from choirbot.ros.figures import hand_over
from choirbot.ros.params import declare


class GoalDrive:
    """A robot driven to its goal by a planner, stopped there: the law hears once that it
    has arrived. Here, beside the law's :meth:`~OptimizationGuidance.command` that it
    serves, so that what it raises there (no planner) names no line of the toolbox's."""

    def __init__(self) -> None:
        #: Whether the robot has arrived at its goal (said once: reset as a solve finishes).
        self.arrived = False

    def input(self, planner: PointToPointPlanner, position: np.ndarray,
              goal: np.ndarray | None) -> tuple[np.ndarray, bool]:  # fmt: skip
        """The input (3,) at ``position`` towards ``goal`` (zero there, or without one), and
        whether the robot has just arrived."""
        if goal is None:
            return np.zeros(3), False
        if planner.arrived(position, goal):
            arrived, self.arrived = not self.arrived, True
            return np.zeros(3), arrived
        return np.append(planner.velocity(position, goal), 0.0), False


def _of_the_solves(name: str, doc: str) -> property:
    """A read-only attribute that laws read, kept by the node's :class:`Solves`."""
    return property(lambda node: getattr(node._solves, name), doc=doc)


class OptimizationGuidance(DistributedControlGuidance):
    """Rounds of a distributed algorithm, one per control step, and a robot driven to
    its :attr:`goal` (none: it holds). A law writes one round of its algorithm
    (:meth:`begin_solve`, :meth:`message`, :meth:`update`, :meth:`finish`: the module
    says when each is called). A round waits (boundedly) for the answers of the service
    calls the law makes with :meth:`call`. ROS parameter ``graph_diameter`` (default
    N - 1, the most it can be): the runner gives the scenario's graph's.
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

    solve = _of_the_solves("solve", "The newest solve this agent knows of.")
    solve_start = _of_the_solves("start", "The round :attr:`solve` begins at (None: none is asked for yet).")
    solving = _of_the_solves("solving", "Whether this agent is in the rounds of solve :attr:`begun`.")
    solve_round = _of_the_solves("rounds", "The rounds of the running (or last) solve done.")
    begun = _of_the_solves("begun", "The solve begun last, the one the rounds are for (:attr:`solve` may be newer).")
    begun_at = _of_the_solves("begun_at", "The round :attr:`begun` began at.")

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
        self._solves = Solves(self._rounds.agent, self.solves_at_start, self.communicator.expected_shape,
                              self.update_frequency, self.get_logger())  # fmt: skip
        #: Where the robot is to go (x, y), or None: it holds.
        self.goal: np.ndarray | None = None
        self._drive = GoalDrive()
        self._calls = PendingCalls(self._answer, self._open_round, self._given_up)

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
        every agent's rounds see the same answers (:mod:`choirbot.guidance.calls`: a
        ``repeatable`` call, a question, is made again while its answer has not come). The
        wait is at most half the exchange's (``exchange_timeout_sec``, before the first
        round half of :data:`~choirbot.core.alive_wait.ALIVE_WAIT_SEC`): the neighbours
        wait for that round too. What ``on_reply`` raises is named, and the robot holds."""
        self._calls.call(what, client, request, on_reply, repeatable)

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        check_solvable(scenario)

    # -- the rounds --------------------------------------------------------------------

    def _open_round(self, now_ns: int, stamp_ns: int | None = None) -> None:
        if not self._calls.defer(now_ns, stamp_ns):  # else the round waits for the answers it needs
            super()._open_round(now_ns, stamp_ns)

    def shared_state(self) -> np.ndarray:
        if self._solves.due(self.round_number):  # the solve begins: its first message
            self._solves.begin()
            if self._solve_code("begin_solve", self.begin_solve)[0]:
                self._solve_code("message", lambda: self._set_message(self.message()))
        return self._solves.message

    def round_header(self) -> tuple[int, ...]:
        return self._solves.header

    def _set_message(self, message: np.ndarray) -> None:
        message = np.asarray(message, dtype=float)
        if message.shape != self._solves.shape:  # raised here, so that the run names no line of the toolbox's
            raise ValueError(f"message() gave shape {message.shape}, not {self._solves.shape}")
        self._solves.set_message(message)

    def _act(self, data: dict[int, np.ndarray]) -> None:
        missing = set(self.in_neighbors) - set(data)
        self._notices.neighbours(missing)
        headers = {j: self.communicator.header(j) for j in self.in_neighbors if j in data}
        for header in headers.values():
            self._hear(*header[1:])
        self._solves.leave_if_superseded()
        if self.solving:
            solves_of = {j: header[0] for j, header in headers.items()}
            why = self._solves.stalled(missing, solves_of, self.communicator.timeout_sec)
            if why:
                self._fail(why)
            else:
                self._round([data[j] for j in self.in_neighbors])
        if missing:
            self._hold(HELD_NEIGHBOURS)
            return
        if self._solves.failed is not None:  # till the next solve
            self._hold(*self._solves.failed)
            return
        try:
            u = usable_input(self.command(), self.dims)
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: hold, and name it
            self._hold(HELD_RAISED, f"command() raised {self._where(exc)}")
            return
        if isinstance(u, str):
            self._hold(HELD_OUTPUT, f"command() {u}")
            return
        self._rounds.add(USABLE, self._round_t())
        self.send_input(u)

    def _round(self, received: list[np.ndarray]) -> None:
        ok, done = self._solve_code("update", lambda: self.update(received))
        if not ok:
            return
        self._solves.rounds += 1
        if not self._solve_code("message", lambda: self._set_message(self.message()))[0]:
            return
        if done:
            self._solves.solving = False
            self.goal, self._drive.arrived = None, False
            if self._solve_code("finish", self.finish)[0]:
                self._solves.done(self.solve_record)
        elif self.solve_round >= self.max_rounds:
            self._fail(f"not done within max_rounds = {self.max_rounds}")

    def _solve_code(self, what: str, function: Callable[[], Any]) -> tuple[bool, Any]:
        """Call the law's code for the running solve: whether it returned, and what; a
        raise fails the solve."""
        try:
            return True, function()
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
            self._fail(f"{what}() raised {self._where(exc)}", HELD_RAISED)
            return False, None

    def _fail(self, why: str, reason: str = HELD_SOLVE) -> None:
        """End the running solve (:meth:`Solves.fail <choirbot.guidance.solves.Solves.fail>`):
        the robot holds, without a goal, until another one begins."""
        self.goal = None
        self._solves.fail(reason, why)

    def _law_raised(self, what: str, exc: Exception) -> None:
        """The law's code outside a solve's rounds raised: the robot holds till the next solve."""
        self.goal, self._solves.failed = None, (HELD_RAISED, f"{what} raised {self._where(exc)}")

    def _where(self, exc: Exception) -> str:
        return where_it_failed(exc, __file__, inspect.getsourcefile(type(self)))

    def _hear(self, solve: int, start: int) -> None:
        if self._solves.hear(solve, start):
            self.solve_announced(solve)

    def command(self) -> np.ndarray:
        """The robot's input this round (3,), while its neighbours' data are in: by
        default towards :attr:`goal` (the planner's velocity), stopped there or without
        one. A law that computes its input itself (an MPC) returns it instead."""
        u, arrived = self._drive.input(self.planner, self.current_pose.position, self.goal)
        if arrived:
            try:
                self.arrive()
            except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
                self._law_raised("arrive()", exc)
        return u

    def report(self) -> None:
        super().report()
        figures = self.law_figures() if hasattr(self, "_calls") else {}  # a node whose start failed has none
        if figures:
            hand_over(LAW_FIGURES, {self._rounds.agent: figures})

    # -- service calls that rounds wait for --------------------------------------------

    def _answer(self, what: str, on_reply: Callable[[Any], None], future: Any) -> None:
        try:
            on_reply(future.result())
        except Exception as exc:  # noqa: BLE001 - the law's code may raise anything: name it
            self._law_raised(f"the answer to {what}", exc)

    def _given_up(self, what: str, waited: float) -> None:
        """The robot keeps its goal: the answer may yet come."""
        self._solves.law_error(what, f"no answer within {waited:.2f} s; the rounds go on without it", self.round_number)

    def _check_timeout(self) -> None:
        wait = self.communicator.timeout_sec if self._round_clock.last is not None else ALIVE_WAIT_SEC
        self._calls.poll(wait / 2)
        super()._check_timeout()

"""Distributed model predictive control (ChoiRbot's ``MPCGuidance``; Richards and How,
2007): every robot regulates its state, its position less its goal, to the origin
within bounds on its state and input, keeping within ``coupling`` of every other
robot's state, each coordinate (:mod:`choirbot.core.mpc`).

A sample lasts ``sample_s``, a whole number K of lockstep rounds, at least N. In its
first N rounds the agents update in label order, one a round, as ChoiRbot's do: agent 0
gathers every agent's plan as the last sample left it (each message's last row), plans,
and passes the table of plans to agent 1, which plans against it and passes it on. At
round N - 1 of every sample, the sample's instant, every robot switches to its new
input and holds it for the sample. An agent plans from its state at that instant,
which it predicts from its odometry and the input it holds until then (exactly, for an
integrator). ChoiRbot's graph: a ring with every agent sending to agent 0.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from choirbot.core.metrics import Convergence, Series
from choirbot.core.mpc import ClosedLoop, InfeasibleMpcError, Mpc, agent_step, closed_loop
from choirbot.core.parameters import LawParameter
from choirbot.errors import ScenarioError
from choirbot.guidance.optimization import OptimizationGuidance


def mpc_of(parameter: Callable[[str], Any]) -> Mpc:
    """The MPC problem of the law's parameters, each by name (a scenario's
    ``parameter``, or a node's attributes). :raises ValueError: naming what is wrong."""
    p = parameter
    return Mpc(int(p("horizon")), float(p("sample_s")), float(p("x_max")), float(p("u_max")), float(p("coupling")),
               np.asarray(p("q"), dtype=float), np.asarray(p("r"), dtype=float))  # fmt: skip


def _states(positions: np.ndarray, scenario: Any) -> np.ndarray:
    """The robots' MPC states (..., N, d): their positions less their goals."""
    d = int(scenario.parameter("dimension"))
    return (positions - scenario.parameter("goals"))[..., :d]


def sample_rows(times: np.ndarray, scenario: Any) -> np.ndarray:
    """The rows of a record at the MPC's sample instants (``N - 1`` rounds, then every
    ``sample_s``), while the record lasts."""
    first, sample = (scenario.n - 1) / scenario.rate_hz, float(scenario.parameter("sample_s"))
    instants = np.arange(first, times[-1] + 1e-9, sample)
    rows = np.searchsorted(times, instants - 1e-6)
    return rows[np.abs(times[np.minimum(rows, len(times) - 1)] - instants) < 1e-6]


def _distances(positions: np.ndarray, scenario: Any) -> tuple[np.ndarray, list[str]]:
    return np.linalg.norm(_states(positions, scenario), axis=1), [f"agent {i}" for i in range(scenario.n)]


def _goals(positions: np.ndarray, scenario: Any) -> np.ndarray:
    """Each goal, a piece of its own (NaN rows break the path): on a robot's lane in 1-D."""
    goals = scenario.parameter("goals").copy()
    if int(scenario.parameter("dimension")) == 1:
        goals[:, 1] = positions[:, 1]
    return np.stack([goals, np.full_like(goals, np.nan)], axis=1).reshape(-1, 2)


def _pairs(n: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(n) for j in range(i + 1, n)]


def _coupling_gaps(x: np.ndarray) -> np.ndarray:
    """Every pair's largest coordinate difference (..., pairs)."""
    return np.stack([np.abs(x[..., i, :] - x[..., j, :]).max(axis=-1) for i, j in _pairs(x.shape[-2])], axis=-1)


def mpc_report(times: np.ndarray, positions: np.ndarray, scenario: Any) -> dict:
    """The run judged at its samples, from the robots' odometry: each constraint's worst
    margin (negative: broken), the closed loop's cost, and the same closed loop computed
    here from the first sample, distributed (how far the robots strayed from it) and
    centralised (its cost, and its QPs' times)."""
    mpc = mpc_of(scenario.parameter)
    x = _states(positions[sample_rows(times, scenario)], scenario)
    if len(x) < 2:
        return {"mpc": {"samples": len(x)}}
    robots = ClosedLoop(x, np.diff(x, axis=0) / mpc.ts, ())
    report = {
        "samples": len(x),
        "worst_margin": {"state_m": float(mpc.x_max - np.abs(x).max()),
                         "input_m_s": float(mpc.u_max - np.abs(robots.inputs).max()),
                         "coupling_m": float(mpc.coupling - _coupling_gaps(x).max())},
        "final_state_max_m": float(np.abs(x[-1]).max()),
        "closed_loop_cost": robots.cost(mpc),
    }  # fmt: skip
    try:  # the distributed loop could fail where the robots strayed from it
        report["distance_from_the_cores_loop_m"] = float(np.abs(x - closed_loop(mpc, x[0], len(x) - 1).states).max())
    except InfeasibleMpcError as exc:
        report["distance_from_the_cores_loop_m"] = f"none: the core's loop from the first sample fails: {exc}"
    central = closed_loop(mpc, x[0], len(x) - 1, central=True)  # a feasible start always has a centralised plan
    return {"mpc": {
        **report,
        "centralised_cost": central.cost(mpc),
        "cost_gap": robots.cost(mpc) / central.cost(mpc) - 1 if central.cost(mpc) > 0 else 0.0,
        "centralised_qp_ms": {"mean": 1e3 * float(np.mean(central.qp_s)), "max": 1e3 * float(np.max(central.qp_s))},
    }}  # fmt: skip


def _series(times: np.ndarray, positions: np.ndarray, scenario: Any) -> list[Series]:
    """Each robot's state, each coordinate, and every pair's coupling margin, over time."""
    x, n = _states(positions, scenario), scenario.n
    coordinates = "xy"[: x.shape[-1]]
    states = x.reshape(len(x), -1)
    labels = [f"agent {i} {c}" if len(coordinates) > 1 else f"agent {i}" for i in range(n) for c in coordinates]
    margins = float(scenario.parameter("coupling")) - _coupling_gaps(x)
    pairs = [f"{i}-{j}" for i, j in _pairs(n)]
    return [("each robot's state: its position less its goal", "m", states, labels),
            ("coupling margin, each pair: coupling - max |x_i - x_j|", "m", margins, pairs)]  # fmt: skip


class MpcGuidance(OptimizationGuidance):
    """Distributed MPC (see the module docstring): one solve that lasts the run, a QP
    per robot per sample (Clarabel). Its message: the table of plans as the agent knows
    it, (N, T, d), and its own plan as the next sample sees it: (N + 1, T, d). The run
    is judged by each robot's distance to its goal, and at its samples by every
    constraint's margin and the closed loop's cost against the centralised MPC's."""

    dimension = LawParameter(1, "coordinates regulated: 1 (x, as ChoiRbot's example) or 2 (x and y)")
    horizon = LawParameter(10, "prediction horizon (samples)", positive=True)
    sample_s = LawParameter(1.0, "sample time (s): each input is held this long", positive=True)
    x_max = LawParameter(10.0, "bound on each coordinate of the state, |x_i| (m)", positive=True)
    u_max = LawParameter(0.5, "bound on each coordinate of the input, |u_i| (m/s)", positive=True)
    coupling = LawParameter(2.0, "most any two robots' states may differ, each coordinate (m)", positive=True)
    q = LawParameter([[1.0]], "state weight Q (dimension x dimension)", kind="matrix", columns="square")
    r = LawParameter([[1.0]], "input weight R (dimension x dimension)", kind="matrix", columns="square")
    goals = LawParameter(kind="floats", per_agent=True, length=2, derive=lambda sc: np.zeros((sc.n, 2)),
                         description="each robot's goal (x, y), its state's origin, m")  # fmt: skip
    max_rounds = LawParameter(10**9, "most rounds the solve may take (it lasts the run)", positive=True)
    gain = max_speed = arrival_m = None  # no planner: the MPC computes the input itself
    convergence = Convergence(
        name="max distance to the goal",
        key="max_goal_distance_m",
        components=_distances,
        record_report=mpc_report,
        series=_series,
        plot_file="mpc.png",
        goal=_goals,
        goal_label="goals",
    )

    def message_shape(self) -> tuple[int, ...]:
        return (self.n_agents + 1, self.horizon, self.dimension)

    def begin_solve(self) -> None:
        self.mpc = mpc_of(lambda name: getattr(self, name))
        self.rounds_per_sample = round(self.sample_s * self.update_frequency)
        self.u = np.zeros(self.dimension)  # the input held
        self.next_u: np.ndarray | None = None  # the next sample's, once planned
        self.qp_s: list[float] = []
        # The others' plans, filled by agent 0 at round 0 (the solve's start) before anyone reads them;
        # zeros till then (a message with NaN would be dropped as broken)
        self.table = np.zeros((self.n_agents, self.horizon, self.dimension))
        self.next_plan = self.mpc.first_plan(self._state_at_the_sample())

    def message(self) -> np.ndarray:
        return np.concatenate([self.table, self.next_plan[None]])

    def update(self, received: list[np.ndarray]) -> bool:
        phase = self.round_number % self.rounds_per_sample
        if phase == self.agent_id:
            self._plan(dict(zip(self.in_neighbors, received, strict=True)))
        if phase == self.n_agents - 1 and self.next_u is not None:  # the sample's instant
            self.u, self.next_u = self.next_u, None
        return False  # it lasts the run

    def _plan(self, messages: dict[int, np.ndarray]) -> None:
        """This agent's turn: plan against the others' plans (agent 0: as each left its
        own last sample; the others: as the agent before passes them on)."""
        me, n = self.agent_id, self.n_agents
        plans = {j: messages[j][n] for j in range(1, n)} if me == 0 else dict(enumerate(messages[me - 1][:n]))
        begun = time.perf_counter()
        try:
            u, now, self.next_plan = agent_step(self.mpc, me, self._state_at_the_sample(), plans)
        except InfeasibleMpcError as exc:
            raise InfeasibleMpcError(f"agent {me}'s QP at t = {self.round_number / self.update_frequency:g} s: "
                                     f"{exc}") from None  # fmt: skip
        self.qp_s.append(time.perf_counter() - begun)
        plans[me] = now
        self.table, self.next_u = np.stack([plans[j] for j in range(n)]), u

    def _state_at_the_sample(self) -> np.ndarray:
        """This robot's state at the coming sample instant: where it is, moved on by the
        input it holds until then."""
        rounds = (self.n_agents - 1 - self.round_number) % self.rounds_per_sample
        x = (self.current_pose.position[:2] - self.goals)[: self.dimension]
        return x + rounds / self.update_frequency * self.u

    def command(self) -> np.ndarray:
        if not self.solving:
            return np.zeros(3)
        return np.concatenate([self.u, np.zeros(3 - self.dimension)])

    def law_figures(self) -> dict:
        qp = np.array(getattr(self, "qp_s", []))
        return (
            {"qps": len(qp), "qp_ms_mean": 1e3 * float(qp.mean()), "qp_ms_max": 1e3 * float(qp.max())}
            if len(qp)
            else {}
        )

    @classmethod
    def check_scenario(cls, scenario: Any) -> None:
        super().check_scenario(scenario)
        where, n = scenario.guidance.cls, scenario.n
        a = scenario.adjacency != 0
        lacking = [f"{i - 1} -> {i}" for i in range(1, n) if not a[i - 1, i]] + [
            f"{j} -> 0" for j in range(1, n) if not a[j, 0]
        ]
        if lacking:
            raise ScenarioError(f"{where} passes the plans down the labels and gathers them at agent 0, as ChoiRbot's "
                                f"does: the graph lacks the edge(s) {', '.join(lacking)}")  # fmt: skip
        dimension = int(scenario.parameter("dimension"))
        if dimension not in (1, 2):
            raise ScenarioError(f"guidance.parameters.dimension must be 1 or 2, got {dimension}")
        try:
            mpc = mpc_of(scenario.parameter)
        except ValueError as exc:
            raise ScenarioError(f"guidance.parameters: {exc}") from None
        if mpc.d != dimension:
            raise ScenarioError(f"guidance.parameters: Q and R are {mpc.d} x {mpc.d}, but dimension is {dimension}")
        rounds = mpc.ts * scenario.rate_hz
        if abs(rounds - round(rounds)) > 1e-9 or round(rounds) < n:
            raise ScenarioError(f"guidance.parameters.sample_s {mpc.ts:g} s is {rounds:g} rounds at guidance.rate_hz "
                                f"{scenario.rate_hz:g}: the MPC needs a whole number of at least N = {n}, "
                                "one per agent's turn")  # fmt: skip
        if mpc.u_max * np.sqrt(dimension) > scenario.model.max_speed + 1e-9:
            diagonal = (
                f" in each of {dimension} coordinates, {mpc.u_max * np.sqrt(dimension):.3g} m/s diagonally,"
                if dimension > 1
                else ""
            )
            raise ScenarioError(f"guidance.parameters.u_max {mpc.u_max:g} m/s{diagonal} is more than a "
                                f"{scenario.robot}'s top speed, {scenario.model.max_speed:g} m/s")  # fmt: skip
        try:
            mpc.check_start(_states(scenario.initial_positions[:, :2], scenario))
        except InfeasibleMpcError as exc:
            raise ScenarioError(
                f"the MPC cannot start: {exc} (initial.positions less guidance.parameters.goals)"
            ) from None

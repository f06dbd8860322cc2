"""An optimisation guidance's solves, without ROS: which solve is the newest an agent
knows of, which one its rounds are for and how far that has come, why the running one
cannot go on, why the robot holds till the next, and what the run is told of each.

The node (:class:`~choirbot.guidance.optimization.OptimizationGuidance`) runs the law's
code and the exchange around one; a test drives it with plain numbers, no DDS.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from choirbot.core.graphs import unreached
from choirbot.errors import ScenarioError
from choirbot.guidance.control_rounds import Logger
from choirbot.guidance.figures import LAW_ERRORS, SOLVES
from choirbot.ros.figures import hand_over


class Solves:
    """An agent's solves, numbered from 1: every agent begins solve ``s`` at the same
    round, its ``start`` (solve 1 at round 0 with ``at_start``, else none till one is
    asked for). A law asks for another at a start ``graph_diameter`` rounds after the
    next, by when every agent has heard of it: each message carries the newest solve
    its sender knows, and its start (:attr:`header`). A newer solve replaces one still
    running: an agent that hears of it leaves the one it is in (its problem has
    changed: the newer one will say), and keeps its goal meanwhile.

    A solve fails, the robot holds until another begins, and the run's report says why,
    when a neighbour's round of it is missing (its data did not come within the
    exchange's wait, or it is not in the solve: its own failed, :meth:`stalled`), when
    it takes too many rounds, or when the law's code raises (:meth:`fail`).

    :param agent: the agent's name in the run's report (``agent_i``).
    :param shape: the shape of every round's message.
    """

    def __init__(self, agent: str, at_start: bool, shape: tuple[int, ...], update_frequency: float, logger: Logger,
                 monotonic: Callable[[], float] = time.monotonic) -> None:  # fmt: skip
        self.agent, self.shape = agent, shape
        #: The newest solve this agent knows of, and the round it begins at.
        self.solve, self.start = (1, 0) if at_start else (0, None)
        self.solving = False
        self.rounds = 0  # rounds of the running (or last) solve done
        #: The solve begun last, the one the rounds are for (:attr:`solve` may be newer), and its start.
        self.begun, self.begun_at = 0, 0
        #: What this agent sends, and the solve it is a round of (0: none: its neighbours' rounds fail).
        self.message, self.message_of = np.zeros(shape), 0
        #: Why the robot holds till the next solve (a HELD_* reason, and what happened), or None.
        self.failed: tuple[str, str] | None = None
        self._update_frequency, self._logger, self._monotonic = update_frequency, logger, monotonic
        self._begun_wall = 0.0  # when (monotonic) the solve begun last began
        self._errors = 0  # law errors so far

    def hear(self, solve: int, start: int) -> bool:
        """Word of solve ``solve``, beginning at round ``start`` (a neighbour's message, or
        the law's request): whether it is newer than any this agent knew of."""
        if solve <= self.solve:
            return False
        self.solve, self.start = solve, start
        return True

    def due(self, round_number: int) -> bool:
        """Whether the newest solve is to begin at round ``round_number`` (or had to, and has not)."""
        return self.start is not None and round_number >= self.start and self.begun != self.solve

    def begin(self) -> None:
        """Begin the newest solve: no message of it yet, and no reason to hold."""
        self.begun, self.begun_at, self.solving, self.rounds = self.solve, self.start, True, 0
        self.message_of = 0
        self.failed = None
        self._begun_wall = self._monotonic()

    def set_message(self, message: np.ndarray) -> None:
        """This round's message, of the solve begun."""
        self.message, self.message_of = message, self.begun

    @property
    def header(self) -> tuple[int, int, int]:
        """The header of this agent's messages: the solve its message is a round of, the
        newest it knows of, and that one's start (0 for none)."""
        return (self.message_of, self.solve, self.start or 0)

    def leave_if_superseded(self) -> None:
        """Leave the running solve if a newer one is known: its problem has changed (the
        newer one will say); the robot keeps its goal meanwhile."""
        if self.solving and self.solve != self.begun:
            self.solving = False
            self._logger.info(f"solve {self.begun} left at its round {self.rounds}: solve {self.solve} is coming")

    def stalled(self, missing: set[int], solves_of: Mapping[int, int], timeout_sec: float) -> str:
        """Why the running solve cannot go on this round ("" when it can): the in-neighbours
        ``missing`` (their data did not come within ``timeout_sec``), or those whose
        message is of another solve (``solves_of``, by in-neighbour: theirs failed or
        never began)."""
        if missing:
            return f"no data from agent(s) {sorted(missing)} within {timeout_sec:g} s"
        outside = [j for j, solve in solves_of.items() if solve != self.begun]
        if outside:
            return f"agent(s) {outside} sent no round of solve {self.begun} (theirs failed or never began)"
        return ""

    def done(self, law_record: Callable[[], dict]) -> None:
        """The solve begun has finished: tell the run its record, with what the law adds."""
        wall = round(self._monotonic() - self._begun_wall, 4)  # the benchmark's: it differs run to run
        record = {**self._record(), "start_round": self.begun_at, "wall_s": wall, **law_record()}
        hand_over(SOLVES, {f"{self.agent} solve {self.begun}": record})
        self._logger.info(f"solve {self.begun} done in {self.rounds} rounds")

    def fail(self, reason: str, why: str) -> None:
        """End the running solve: the robot holds till another begins (counted as
        ``reason``), and its neighbours' rounds of it fail too (its messages are of none)."""
        self.solving, self.message_of, self.failed = False, 0, (reason, why)
        self._logger.error(f"solve {self.begun} failed at its round {self.rounds}: {why}; holding")
        hand_over(SOLVES, {f"{self.agent} solve {self.begun}": {**self._record(), "failed": why}})

    def law_error(self, what: str, why: str, round_number: int) -> None:
        """Say what the law's code outside its solves got wrong in round ``round_number``."""
        self._errors += 1
        self._logger.error(f"{what}: {why}")
        t = round_number / self._update_frequency
        hand_over(LAW_ERRORS, {f"{self.agent} error {self._errors}": f"t = {t:g} s: {what}: {why}"})

    def _record(self) -> dict:
        """What every record of this agent's part in the solve begun holds."""
        return {"solve": self.begun, "rounds": self.rounds, "t": self.begun_at / self._update_frequency}


def check_solvable(scenario: Any) -> None:
    """Raise :class:`~choirbot.errors.ScenarioError` unless the scenario's team can solve
    together: on its graph as it is (not time-varying), strongly connected."""
    if scenario.edge_probability < 1:
        raise ScenarioError(f"{scenario.guidance.cls} solves on the graph as it is: a time-varying graph "
                            "(graph.time_varying) would drop rounds of its solves")  # fmt: skip
    a = scenario.adjacency
    deaf, unheard = unreached(a, [0]), unreached(a.T, [0])  # strongly connected: 0 reaches all, all reach 0
    if deaf or unheard:
        who = f"agents {deaf} never hear from agent 0" if deaf else f"agent 0 never hears from agents {unheard}"
        raise ScenarioError(f"the graph is not connected: {who}, and the team solves together")

"""A distributed-control guidance's round machinery on its own, without DDS: which round
a time falls on, when an open round's wait is over, what an agent says as it holds, what
its run is told of its law's holds, and which edges of a time-varying graph are up."""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace

import numpy as np
import pytest

from choirbot.core.alive_wait import ALIVE_WAIT_SEC
from choirbot.core.graphs import active_in_neighbors, draw_number
from choirbot.guidance.control_rounds import (
    HELD_NEIGHBOURS,
    HELD_OUTPUT,
    HELD_RAISED,
    LAW_FAILING_S,
    EdgeDraws,
    HoldNotices,
    RoundClock,
    RoundOutcomes,
)
from choirbot.guidance.figures import LAW_FAILING, LAW_HOLDS
from choirbot.ros.figures import FIGURES_VARIABLE, read_figures


class Clock:
    """A monotonic clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Exchange:
    """The exchange as a round sees it: who has been heard, who owes this round, who is gone."""

    def __init__(self, timeout_sec: float = 0.5, heard=(), unanswered=(), gone=()) -> None:
        self.timeout_sec, self.heard = timeout_sec, set(heard)
        self._unanswered, self._gone = set(unanswered), set(gone)
        self.max_round_lead, self.round_lag = None, 0
        self.result: dict | None = None
        self.asked: list[bool] = []  # the ``final`` of each round_result

    def round_result(self, in_neighbors, final):
        self.asked.append(final)
        return self.result

    def unanswered(self, in_neighbors):
        return self._unanswered & set(in_neighbors)

    def gone(self, in_neighbors):
        return self._gone & set(in_neighbors)


class Logger:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, message: str) -> bool:
        self.lines.append(("info", message))
        return True

    def warning(self, message: str) -> bool:
        self.lines.append(("warning", message))
        return True

    def error(self, message: str) -> bool:
        self.lines.append(("error", message))
        return True


def test_a_round_is_the_tick_of_the_shared_clock_a_time_falls_on_and_is_begun_once():
    clock = RoundClock(20.0)  # 50 ms rounds
    assert clock.begin(0) == 0
    assert clock.begin(24_999_999) is None  # still round 0: a repeated tick
    assert clock.begin(25_000_000) == 1  # half a period on: the next tick is nearer
    assert clock.begin(74_999_999) is None
    assert clock.begin(75_000_000) == 2 and clock.last == 2
    assert clock.begin(10_000_000_000) == 200


def test_a_round_is_collected_only_while_open_and_closes_once_its_data_are_in():
    clock, exchange = RoundClock(20.0), Exchange()
    exchange.result = {1: np.zeros(3)}
    assert clock.collect(exchange, [1], final=False) is None and exchange.asked == []  # none open: not asked
    clock.open()
    exchange.result = None  # still waiting
    assert clock.collect(exchange, [1], final=False) is None
    exchange.result = {1: np.ones(3)}
    assert clock.collect(exchange, [1], final=True) == exchange.result
    assert exchange.asked == [False, True]
    assert clock.collect(exchange, [1], final=True) is None and len(exchange.asked) == 2  # closed


def test_on_timers_a_round_waits_the_exchange_s_timeout_or_the_start_up_of_one_never_heard():
    now = Clock()
    clock = RoundClock(20.0, monotonic=now)
    heard = Exchange(timeout_sec=0.5, heard={1, 2})
    assert not clock.wait_over(heard, [1, 2], lockstep=False)  # no round open
    clock.open()
    now.now = 0.4
    assert not clock.wait_over(heard, [1, 2], lockstep=False)
    now.now = 0.6
    assert clock.wait_over(heard, [1, 2], lockstep=False)
    silent = Exchange(timeout_sec=0.5, heard={1})  # 2 never heard: it is given its start-up
    assert not clock.wait_over(silent, [1, 2], lockstep=False)
    now.now = ALIVE_WAIT_SEC + 0.1
    assert clock.wait_over(silent, [1, 2], lockstep=False)


def test_in_lockstep_a_round_waits_for_a_neighbour_as_long_as_it_is_alive():
    now = Clock()
    clock = RoundClock(20.0, monotonic=now)
    clock.open()
    now.now = 0.6  # past the timeout
    alive = Exchange(timeout_sec=0.5, heard={1, 2}, unanswered={2})
    assert not clock.wait_over(alive, [1, 2], lockstep=True)
    gone = Exchange(timeout_sec=0.5, heard={1, 2}, unanswered={2}, gone={2})
    assert clock.wait_over(gone, [1, 2], lockstep=True)
    now.now = ALIVE_WAIT_SEC + 0.1  # alive, but stuck
    assert clock.wait_over(alive, [1, 2], lockstep=True)


def test_which_rounds_of_a_neighbour_count_on_timers_and_in_lockstep():
    clock = RoundClock(20.0)
    lockstep = Exchange(timeout_sec=0.5)
    clock.bound(lockstep, lockstep=True, lead_sec=5.0)
    assert (lockstep.max_round_lead, lockstep.round_lag) == (100, 0)  # its own round only
    timers = Exchange(timeout_sec=0.5)
    clock.bound(timers, lockstep=False, lead_sec=5.0)
    assert (timers.max_round_lead, timers.round_lag) == (100, 10)  # data as old as the timeout
    short = Exchange(timeout_sec=0.05)
    clock.bound(short, lockstep=False, lead_sec=5.0)
    assert short.round_lag == 2  # at least TIMER_ROUND_LAG: ticks fall at different phases


def test_an_agent_says_once_whose_data_went_missing_and_whose_came_back():
    logger = Logger()
    notices = HoldNotices(logger)
    notices.neighbours({3})
    notices.neighbours({3})  # still holding: nothing more
    assert logger.lines == [("warning", "no data from neighbours [3]: holding position")]
    notices.neighbours({1, 3})
    notices.neighbours({1})
    notices.neighbours(set())
    assert logger.lines[1:] == [
        ("warning", "no data from neighbours [1]: holding position"),
        ("info", "neighbours [3] are back"),
        ("info", "neighbours [1] are back"),
        ("info", "all neighbours present: resuming"),
    ]
    assert notices.missing == set()


def test_a_pose_source_gone_quiet_holds_the_agent_and_is_said_once_each_way():
    logger = Logger()
    notices = HoldNotices(logger)
    never = SimpleNamespace(position=None, age=lambda: 99.0)
    assert not notices.pose(never, 0.5)  # no pose yet: nothing to hold for
    quiet = SimpleNamespace(position=np.zeros(3), age=lambda: 0.7)
    assert notices.pose(quiet, 0.5) and notices.pose(quiet, 0.5) and notices.pose_lost
    fresh = SimpleNamespace(position=np.zeros(3), age=lambda: 0.1)
    assert not notices.pose(fresh, 0.5)
    assert logger.lines == [("warning", "no pose for 0.5 s: holding"), ("info", "pose is back: resuming")]


def handed_over(tmp_path, monkeypatch) -> Callable[[], dict]:
    """Have the code under test hand its figures over to ``tmp_path``: what it handed over, read back."""
    monkeypatch.setenv(FIGURES_VARIABLE, str(tmp_path))
    return lambda: read_figures(tmp_path)


@pytest.fixture
def figures(tmp_path, monkeypatch):
    return handed_over(tmp_path, monkeypatch)


def test_the_run_hears_of_each_reason_a_law_held_for_once_and_of_a_law_that_never_gave_an_input(figures):
    rate = 20.0
    failing = RoundOutcomes("agent_1", rate)
    for k in range(int(LAW_FAILING_S * rate) - 1):
        failing.law_held(HELD_OUTPUT if k % 2 else HELD_RAISED, f"gave {k}", k / rate)
    assert LAW_FAILING not in figures()
    assert set(figures()[LAW_HOLDS]) == {f"agent_1 {HELD_RAISED}", f"agent_1 {HELD_OUTPUT}"}
    assert figures()[LAW_HOLDS][f"agent_1 {HELD_RAISED}"] == {"agent": "agent_1", "reason": HELD_RAISED,
                                                              "what": "gave 0", "t": 0.0}  # fmt: skip
    failing.add(HELD_NEIGHBOURS, 0.95)  # not the law's: it does not count
    failing.law_held(HELD_OUTPUT, "gave the last", 1.0)  # the 20th of the law's rounds
    assert figures()[LAW_FAILING] == {"agent_1": {"what": "gave the last", "t": 1.0}}
    failing.law_held(HELD_OUTPUT, "gave more", 1.05)
    assert figures()[LAW_FAILING] == {"agent_1": {"what": "gave the last", "t": 1.0}}  # said once
    assert failing.held == {HELD_RAISED: 10, HELD_OUTPUT: 11, HELD_NEIGHBOURS: 1}

    once_usable = RoundOutcomes("agent_2", rate)
    once_usable.add("usable", 0.0)
    for k in range(int(LAW_FAILING_S * rate) + 5):
        once_usable.law_held(HELD_RAISED, "raised", k / rate)
    assert "agent_2" not in figures()[LAW_FAILING]


def test_a_time_varying_graph_shows_a_round_the_neighbours_whose_edges_are_up():
    data = {j: np.full(3, float(j)) for j in (1, 2, 4)}
    fixed = EdgeDraws(0, [1, 2, 4], 5, probability=1.0, seed=7, period_sec=0.1)
    assert fixed.up(3, 20.0, data) is data
    varying = EdgeDraws(0, [1, 2, 4], 5, probability=0.5, seed=7, period_sec=0.1)
    seen = []
    for r in range(60):
        up = varying.up(r, 20.0, data)
        expected = active_in_neighbors(0, [1, 2, 4], 5, draw_number(r, 20.0, 0.1), 0.5, 7)
        assert list(up) == expected and all(up[j] is data[j] for j in up)
        seen.append(tuple(up))
    assert all(seen[r] == seen[r - 1] for r in range(1, 60) if r % 2)  # drawn again every 2 rounds (0.1 s)
    assert len(set(seen)) > 1 and any(len(s) < 3 for s in seen)
